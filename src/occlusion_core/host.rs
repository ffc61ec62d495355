//! What a host engine hands the core each frame, and `record`: the core's
//! passes into the host's command buffer, with the barriers into and out of
//! the host's layouts. Never submits, never waits.

use super::{DebugView, FrameSettings, OcclusionCore};
use crate::camera::View;
use crate::error::{Error, Result};
use crate::gpu::{vk, Image, ImageDesc};
use crate::graph::{Access, FrameGraph, ImageId, ImportState, PassKey, Queue};
use crate::passes::cone_trace::VISIBILITY_FORMAT;
use crate::passes::gbuffer::GBuffer;
use crate::passes::gbuffer_conventions::{depth_format_ok, normal_format_channels, GBufferConventions};
use crate::passes::resolve::OutputQuantity;
use crate::passes::screen::Screen;
use crate::passes::specular_occlusion::{Roughness, SpecularJob, SPECULAR_FORMAT};

/// One of the host's images: a single-level 2D image, a view of it, and
/// the layout it is in when the core's commands start (`layout`) and must
/// be in when they end (`final_layout`). The core reads and writes its
/// top-left `FrameInputs::render_size` corner.
#[derive(Clone, Copy, Debug)]
pub struct HostImage {
    /// The image (single level, single layer, 2D).
    pub image: vk::Image,
    /// For a depth/stencil image, a view of the DEPTH aspect only.
    pub view: vk::ImageView,
    /// The image's format (and the view's).
    pub format: vk::Format,
    /// Width and height in pixels: at least the render size.
    pub extent: [u32; 2],
    /// The image's sample count: the core reads single-sample images only
    /// (a multisampled G-buffer is resolved by the host first).
    pub samples: vk::SampleCountFlags,
    /// The layout the image is in when the core's commands start
    /// (`UNDEFINED` allowed for `output`, whose contents are not read).
    pub layout: vk::ImageLayout,
    /// The layout the core leaves the image in.
    pub final_layout: vk::ImageLayout,
}

/// Everything a frame needs from the host.
#[derive(Clone, Copy, Debug)]
pub struct FrameInputs {
    /// The matrix the G-buffer was drawn with (world → clip, depth 0..1,
    /// reversed if `conventions.depth` says so, +Y up in clip space, pixel
    /// row 0 at the top) and the eye.
    pub view: View,
    /// Depth in 0..1, background at the far end (1, or 0 reversed); sampled
    /// (SAMPLED usage). A depth format (D16, X8_D24, D32, or one with
    /// stencil, viewed as DEPTH) or R32_SFLOAT.
    pub depth: HostImage,
    /// World normal on the side the camera sees (by the triangle's face,
    /// not the interpolated normal), encoded as `conventions.normal` says;
    /// sampled, a float, UNORM or SNORM format with the channels the
    /// encoding reads.
    pub normal: HostImage,
    /// How `depth` and `normal` encode their values.
    pub conventions: GBufferConventions,
    /// World position in xyz, w = 1 on geometry, RGBA32F; sampled. `None`:
    /// the core reconstructs it from depth (~1e-4 of the view distance less
    /// precise, see docs/integration.md).
    pub position: Option<HostImage>,
    /// Base colour in rgb, sampled; only `OutputQuantity::Radiance` reads it.
    pub albedo: Option<HostImage>,
    /// The pixels the frame computes, the top-left corner of every image
    /// (`None`: the output's extent). Dynamic resolution: at most
    /// `CoreSettings::max_render_size`, and a new size each frame costs no
    /// allocation.
    pub render_size: Option<[u32; 2]>,
    /// Written by the core: `CoreSettings::output_format` with STORAGE usage.
    /// E/π (irradiance) or albedo/π · E (radiance) on geometry with A = 1,
    /// the environment's radiance with A = 0 elsewhere.
    pub output: HostImage,
    /// The output, the tracer's parameters and resolution, and the visibility
    /// views (the voxel view is the CLI's).
    pub settings: FrameSettings,
    /// Written by the core when given: the full-resolution visibility the
    /// resolve read, as `visibility_tiles()` tiles stacked vertically
    /// (`VISIBILITY_FORMAT` RGBA16_SNORM, TRANSFER_DST usage; tile k at row
    /// k·`extent[1]`/tiles, each at least the render size, the frame in its
    /// top-left corner). Tile 0 holds (AO, bent normal xyz); then the
    /// values, four per texel: the N sector visibilities (value i), then the
    /// light visibilities (value N + l; value j is tile 1 + j/4, channel
    /// j mod 4). Only for methods that trace.
    pub visibility: Option<HostImage>,
    /// Written by the core when given: AO and the bent normal alone, tile 0
    /// of `visibility` (`VISIBILITY_FORMAT`, TRANSFER_DST usage, at least
    /// the render size). Only for methods that trace.
    pub ao_bent: Option<HostImage>,
    /// Written by the core when given: specular occlusion, the visibility of
    /// each pixel's GGX lobe (docs/integration.md, `occlusion::specular`).
    /// Only for methods that trace.
    pub specular: Option<SpecularOutput>,
    /// Whether the host shades the extracted lights (`OcclusionCore::lights`)
    /// itself: the output then leaves them out, and the host adds, per
    /// light, its visibility × its radiance × the cap's irradiance at the
    /// normal (`dirocc::cap_irradiance`) / π, as the resolve would.
    pub host_shades_lights: bool,
}

/// Specular occlusion for a host: where it goes and the roughness it is for.
#[derive(Clone, Copy, Debug)]
pub struct SpecularOutput {
    /// `SPECULAR_FORMAT` (RG32F) with STORAGE usage: per pixel (the sector
    /// estimate, the bent-cone baseline), 1 on the background.
    pub output: HostImage,
    /// Perceptual GGX roughness (α = roughness²) in its r channel, sampled;
    /// `None`: `constant_roughness` everywhere.
    pub roughness: Option<HostImage>,
    /// Every pixel's roughness where no image is given, in 0..=1.
    pub constant_roughness: f32,
}

impl OcclusionCore {
    /// Records one frame into `cmd` (recording, outside any rendering).
    /// `slot` is the host's frame-in-flight index (`0..frames_in_flight`):
    /// the host guarantees that the frame it last recorded with this slot
    /// has completed (its fence was waited for), which is when the core
    /// reads that frame's timings (`take_timings`). The host submits `cmd`.
    pub fn record(&mut self, cmd: vk::CommandBuffer, slot: usize, inputs: &FrameInputs) -> Result<()> {
        let screen = check_inputs(inputs, self.settings.max_render_size)?;
        let size = screen.size;
        let format = self.resolve.output_format().format();
        if inputs.output.format != format {
            return Err(Error::Invalid(format!(
                "FrameInputs::output is {:?}; this core writes {format:?} (storage; CoreSettings::output_format)",
                inputs.output.format
            )));
        }
        self.check_visibility_output(inputs, size)?;
        self.check_specular_output(inputs, size)?;
        self.check_ao_bent_output(inputs, size)?;
        let mut request = self.request(inputs.settings, inputs.view, screen, None)?;
        request.shade_lights = !inputs.host_shades_lights;
        self.begin_slot(slot, &request.trace)?;
        let wrap = |name: &str, h: &HostImage, usage| {
            let desc = ImageDesc { format: h.format, extent: [h.extent[0], h.extent[1], 1], mip_levels: 1, usage };
            Image::external(&self.gpu, name, desc, h.image, h.view)
        };
        let sampled = vk::ImageUsageFlags::SAMPLED;
        let depth = wrap("host depth", &inputs.depth, sampled);
        let normal = wrap("host normal", &inputs.normal, sampled);
        let position = inputs.position.map(|p| wrap("host position", &p, sampled));
        let albedo = inputs.albedo.map(|a| wrap("host albedo", &a, sampled));
        let output = wrap("host output", &inputs.output, vk::ImageUsageFlags::STORAGE);
        let visibility = inputs.visibility.map(|v| wrap("host visibility", &v, vk::ImageUsageFlags::TRANSFER_DST));
        let ao_bent = inputs.ao_bent.map(|v| wrap("host ao and bent normal", &v, vk::ImageUsageFlags::TRANSFER_DST));
        let specular =
            inputs.specular.map(|s| wrap("host specular occlusion", &s.output, vk::ImageUsageFlags::STORAGE));
        let roughness = inputs.specular.and_then(|s| s.roughness).map(|r| wrap("host roughness", &r, sampled));
        let index = self.next_index();
        let mut frames = self.take_frames();
        let result = (|| {
            let mut g = FrameGraph::new();
            fn import<'a>(g: &mut FrameGraph<'a>, image: &'a Image, h: &HostImage) -> ImageId {
                g.import_image(&image.name, image, ImportState::External(h.layout))
            }
            let depth_id = import(&mut g, &depth, &inputs.depth);
            let normal_id = import(&mut g, &normal, &inputs.normal);
            let position_id = match (&position, &inputs.position) {
                (Some(p), Some(h)) => import(&mut g, p, h),
                _ => self.position_from_depth.add(&mut g, depth_id, &inputs.conventions, inputs.view, screen),
            };
            let albedo_id = match (&albedo, &inputs.albedo) {
                (Some(a), Some(h)) => import(&mut g, a, h),
                _ => self.unit_albedo(&mut g),
            };
            let output_id = import(&mut g, &output, &inputs.output);
            let gb = GBuffer {
                depth: depth_id,
                normal: normal_id,
                albedo: albedo_id,
                position: position_id,
                conventions: inputs.conventions,
            };
            request.target = Some(output_id);
            let frame = self.add_frame(&mut g, gb, None, &request)?;
            let visibility_id = match (&visibility, &inputs.visibility) {
                (Some(v), Some(h)) => {
                    let id = import(&mut g, v, h);
                    let tiles = self.visibility_tiles();
                    let key = PassKey::VisibilityExport;
                    export_visibility(&mut g, key, frame.visibility, id, size, [tiles, h.extent[1] / tiles]);
                    Some((id, *h))
                }
                _ => {
                    g.skip(PassKey::VisibilityExport, "the host asked for no visibility (FrameInputs::visibility)");
                    None
                }
            };
            let ao_bent_id = match (&ao_bent, &inputs.ao_bent) {
                (Some(v), Some(h)) => {
                    let id = import(&mut g, v, h);
                    export_visibility(&mut g, PassKey::AoBentExport, frame.visibility, id, size, [1, 0]);
                    Some((id, *h))
                }
                _ => {
                    g.skip(PassKey::AoBentExport, "the host asked for no AO image (FrameInputs::ao_bent)");
                    None
                }
            };
            let mut hand_back = vec![(depth_id, inputs.depth), (normal_id, inputs.normal), (output_id, inputs.output)];
            if let Some(h) = inputs.position {
                hand_back.push((position_id, h));
            }
            if let Some(h) = inputs.albedo {
                hand_back.push((albedo_id, h));
            }
            hand_back.extend(visibility_id);
            hand_back.extend(ao_bent_id);
            hand_back.extend(self.add_specular(&mut g, inputs, (&specular, &roughness), gb, frame.visibility, screen));
            let layouts: Vec<_> = hand_back.iter().map(|(id, h)| (*id, h.final_layout)).collect();
            g.hand_back(&layouts);
            g.execute(&self.gpu, &mut frames[slot], cmd, index)
        })();
        match result {
            Ok(executed) => {
                // Counted as submitted: the host submits what it recorded
                // (a frame it drops must not be followed by one that assumes
                // its cached work; see docs/integration.md).
                self.finish_frame(frames, slot, Some(executed), true);
                Ok(())
            }
            Err(e) => {
                self.finish_frame(frames, slot, None, true);
                Err(e)
            }
        }
    }
}

impl OcclusionCore {
    /// The specular occlusion pass where the host asked for it (its images
    /// imported, to be handed back), else its skip.
    fn add_specular<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        inputs: &FrameInputs,
        (output, roughness): (&'a Option<Image>, &'a Option<Image>),
        gb: GBuffer,
        visibility: ImageId,
        screen: Screen,
    ) -> Vec<(ImageId, HostImage)> {
        let (Some(s), Some(image)) = (inputs.specular, output) else {
            g.skip(PassKey::SpecularOcclusion, "the host asked for no specular occlusion (FrameInputs::specular)");
            return Vec::new();
        };
        let mut handed = Vec::new();
        let target = g.import_image(&image.name, image, ImportState::External(s.output.layout));
        handed.push((target, s.output));
        let roughness = match (roughness, s.roughness) {
            (Some(r), Some(h)) => {
                let id = g.import_image(&r.name, r, ImportState::External(h.layout));
                handed.push((id, h));
                Roughness::Image(id)
            }
            _ => Roughness::Constant(s.constant_roughness),
        };
        let job = SpecularJob {
            gb,
            visibility,
            cones: &self.cone_table,
            lights: &self.environment.light_table,
            roughness,
            stand_in: self.unit_albedo(g),
            eye: inputs.view.eye,
            screen,
            target,
        };
        self.specular.add(g, job);
        handed
    }

    fn check_specular_output(&self, inputs: &FrameInputs, [w, h]: [u32; 2]) -> Result<()> {
        let Some(s) = inputs.specular else { return Ok(()) };
        if !self.settings.traces() {
            return Err(Error::Invalid(format!(
                "FrameInputs::specular: the {} method traces nothing",
                self.settings.method.name()
            )));
        }
        let o = s.output;
        if o.format != SPECULAR_FORMAT
            || o.extent[0] < w
            || o.extent[1] < h
            || o.samples != vk::SampleCountFlags::TYPE_1
        {
            return Err(Error::Invalid(format!(
                "FrameInputs::specular.output is {:?} {}x{} ({:?} samples); expected {SPECULAR_FORMAT:?}, \
                 single-sample, at least the render size {w}x{h}",
                o.format, o.extent[0], o.extent[1], o.samples
            )));
        }
        if !(0.0..=1.0).contains(&s.constant_roughness) {
            return Err(Error::Invalid(format!(
                "FrameInputs::specular.constant_roughness is {}; expected 0..=1",
                s.constant_roughness
            )));
        }
        if let Some(r) = s.roughness {
            let channels = normal_format_channels(r.format);
            if channels.is_none() || r.extent[0] < w || r.extent[1] < h || r.samples != vk::SampleCountFlags::TYPE_1 {
                return Err(Error::Invalid(format!(
                    "FrameInputs::specular.roughness is {:?} {}x{} ({:?} samples); expected a single-sample float, \
                     UNORM or SNORM colour image of at least the render size {w}x{h}",
                    r.format, r.extent[0], r.extent[1], r.samples
                )));
            }
        }
        Ok(())
    }

    /// The tiles of `FrameInputs::visibility` (its height is the output's
    /// times this): 1 + ⌈(N + L) / 4⌉ for N traced sectors and L extracted
    /// lights; 0 where nothing is traced.
    pub fn visibility_tiles(&self) -> u32 {
        match self.settings.traces() {
            true => crate::occlusion::visibility_tiles(self.cone_table.sectors, self.environment.light_table.count),
            false => 0,
        }
    }

    fn check_ao_bent_output(&self, inputs: &FrameInputs, [w, h]: [u32; 2]) -> Result<()> {
        let Some(v) = inputs.ao_bent else { return Ok(()) };
        if self.visibility_tiles() == 0 {
            return Err(Error::Invalid(format!(
                "FrameInputs::ao_bent: the {} method traces nothing",
                self.settings.method.name()
            )));
        }
        if v.format != VISIBILITY_FORMAT
            || v.extent[0] < w
            || v.extent[1] < h
            || v.samples != vk::SampleCountFlags::TYPE_1
        {
            return Err(Error::Invalid(format!(
                "FrameInputs::ao_bent is {:?} {}x{} ({:?} samples); expected {VISIBILITY_FORMAT:?}, single-sample, \
                 at least the render size {w}x{h}",
                v.format, v.extent[0], v.extent[1], v.samples
            )));
        }
        Ok(())
    }

    fn check_visibility_output(&self, inputs: &FrameInputs, [w, h]: [u32; 2]) -> Result<()> {
        let Some(v) = inputs.visibility else { return Ok(()) };
        let tiles = self.visibility_tiles();
        if tiles == 0 {
            return Err(Error::Invalid(format!(
                "FrameInputs::visibility: the {} method traces nothing",
                self.settings.method.name()
            )));
        }
        let fits = v.extent[0] >= w && v.extent[1].is_multiple_of(tiles) && v.extent[1] / tiles >= h;
        if v.format != VISIBILITY_FORMAT || !fits || v.samples != vk::SampleCountFlags::TYPE_1 {
            return Err(Error::Invalid(format!(
                "FrameInputs::visibility is {:?} {}x{} ({:?} samples); expected {VISIBILITY_FORMAT:?}, \
                 single-sample, {tiles} equal tiles stacked, each at least the render size {w}x{h} (e.g. {w}x{})",
                v.format,
                v.extent[0],
                v.extent[1],
                v.samples,
                h * tiles
            )));
        }
        Ok(())
    }
}

/// Copies the full-resolution visibility tiles (`size` each, stacked at
/// that height) into the host's image, whose `tiles` are `host_rows` tall
/// each (checked by `check_visibility_output`).
fn export_visibility(
    g: &mut FrameGraph,
    key: PassKey,
    visibility: ImageId,
    host: ImageId,
    size: [u32; 2],
    [tiles, host_rows]: [u32; 2],
) {
    g.pass(key, Queue::Transfer).read(visibility, Access::TransferRead).write(host, Access::TransferWrite).record(
        move |cx| {
            let (src, dst) = (cx.image(visibility), cx.image(host));
            let [w, h] = size;
            let regions: Vec<_> = (0..tiles).map(|k| ([0, k * h, 0], [0, k * host_rows, 0], [w, h, 1])).collect();
            cx.rec.copy_image_regions(src, dst, &regions);
            Ok(())
        },
    );
}

/// The render size and the allocation it lies in (`max`:
/// `CoreSettings::max_render_size`), once every input is checked.
fn check_inputs(inputs: &FrameInputs, max: Option<[u32; 2]>) -> Result<Screen> {
    let size = inputs.render_size.unwrap_or(inputs.output.extent);
    if size[0] == 0 || size[1] == 0 || size[0] > 16384 || size[1] > 16384 {
        return Err(Error::Invalid(format!("render size {}x{} is outside 1..=16384", size[0], size[1])));
    }
    let screen = match max {
        Some(max) if size[0] > max[0] || size[1] > max[1] => {
            return Err(Error::Invalid(format!(
                "FrameInputs::render_size {}x{} exceeds CoreSettings::max_render_size {}x{}",
                size[0], size[1], max[0], max[1]
            )))
        }
        Some(max) => Screen { size, alloc: max },
        None => Screen::exact(size),
    };
    let mut named = vec![("depth", inputs.depth), ("normal", inputs.normal), ("output", inputs.output)];
    named.extend(inputs.position.map(|p| ("position", p)));
    named.extend(inputs.albedo.map(|a| ("albedo", a)));
    for (name, h) in named {
        if h.extent[0] < size[0] || h.extent[1] < size[1] {
            return Err(Error::Invalid(format!(
                "FrameInputs::{name} is {}x{}, smaller than the render size {}x{}",
                h.extent[0], h.extent[1], size[0], size[1]
            )));
        }
        if h.samples != vk::SampleCountFlags::TYPE_1 {
            return Err(Error::Invalid(format!(
                "FrameInputs::{name} has {:?} samples: the core reads single-sample images (resolve a \
                 multisampled G-buffer first)",
                h.samples
            )));
        }
    }
    let c = &inputs.conventions;
    c.check().map_err(|e| Error::Invalid(format!("FrameInputs::conventions: {e}")))?;
    if !depth_format_ok(inputs.depth.format) {
        return Err(Error::Invalid(format!(
            "FrameInputs::depth is {:?}: expected a depth format (D16, X8_D24, D32, with or without stencil) or R32_SFLOAT",
            inputs.depth.format
        )));
    }
    match normal_format_channels(inputs.normal.format) {
        Some(n) if n >= c.normal.channels() => {}
        Some(n) => {
            return Err(Error::Invalid(format!(
                "FrameInputs::normal is {:?} ({n} channels): the {:?} encoding reads {}",
                inputs.normal.format,
                c.normal,
                c.normal.channels()
            )))
        }
        None => {
            return Err(Error::Invalid(format!(
                "FrameInputs::normal is {:?}: expected a float, UNORM or SNORM colour format",
                inputs.normal.format
            )))
        }
    }
    if let Some(p) = inputs.position {
        if p.format != crate::passes::gbuffer::POSITION_FORMAT {
            return Err(Error::Invalid(format!(
                "FrameInputs::position is {:?}; expected R32G32B32A32_SFLOAT",
                p.format
            )));
        }
    }
    if inputs.settings.debug_view == Some(DebugView::Voxels) {
        return Err(Error::Invalid("the voxel view draws into the CLI's own image, not FrameInputs::output".into()));
    }
    if inputs.settings.output_quantity == OutputQuantity::Radiance && inputs.albedo.is_none() {
        return Err(Error::Invalid("radiance output needs FrameInputs::albedo (or ask for irradiance)".into()));
    }
    Ok(screen)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passes::gbuffer_conventions::NormalEncoding;
    use crate::passes::resolve::HDR_FORMAT;

    fn image(format: vk::Format) -> HostImage {
        HostImage {
            image: vk::Image::null(),
            view: vk::ImageView::null(),
            format,
            extent: [64, 32],
            samples: vk::SampleCountFlags::TYPE_1,
            layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            final_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        }
    }

    fn inputs() -> FrameInputs {
        FrameInputs {
            view: View { view_proj: glam::Mat4::IDENTITY, eye: glam::Vec3::ZERO },
            depth: image(vk::Format::D32_SFLOAT),
            normal: image(vk::Format::R16G16B16A16_SFLOAT),
            conventions: GBufferConventions::default(),
            position: None,
            albedo: None,
            output: image(HDR_FORMAT),
            settings: FrameSettings { output_quantity: OutputQuantity::Irradiance, ..Default::default() },
            render_size: None,
            visibility: None,
            ao_bent: None,
            specular: None,
            host_shades_lights: false,
        }
    }

    fn check(i: &FrameInputs) -> Result<Screen> {
        check_inputs(i, None)
    }

    fn refusal(i: &FrameInputs) -> String {
        check(i).expect_err("refused").to_string()
    }

    #[test]
    fn the_default_inputs_and_every_listed_depth_format_pass() {
        check(&inputs()).unwrap();
        for f in [vk::Format::D16_UNORM, vk::Format::D24_UNORM_S8_UINT, vk::Format::D32_SFLOAT_S8_UINT] {
            check(&FrameInputs { depth: image(f), ..inputs() }).unwrap();
        }
        let octahedral =
            GBufferConventions { normal: NormalEncoding::Octahedral { multiply: 1.0, add: 0.0 }, ..Default::default() };
        check(&FrameInputs { normal: image(vk::Format::R16G16_SNORM), conventions: octahedral, ..inputs() }).unwrap();
    }

    #[test]
    fn wrong_inputs_are_refused_by_name() {
        let mut msaa = inputs();
        msaa.depth.samples = vk::SampleCountFlags::TYPE_4;
        let e = refusal(&msaa);
        assert!(e.contains("FrameInputs::depth") && e.contains("TYPE_4"), "{e}");

        let e = refusal(&FrameInputs { depth: image(vk::Format::R8G8B8A8_UNORM), ..inputs() });
        assert!(e.contains("FrameInputs::depth is R8G8B8A8_UNORM"), "{e}");

        // Two channels cannot hold xyz.
        let e = refusal(&FrameInputs { normal: image(vk::Format::R16G16_SFLOAT), ..inputs() });
        assert!(e.contains("FrameInputs::normal") && e.contains("reads 3"), "{e}");

        let e = refusal(&FrameInputs { normal: image(vk::Format::R32G32B32A32_UINT), ..inputs() });
        assert!(e.contains("FrameInputs::normal is R32G32B32A32_UINT"), "{e}");

        let zero = GBufferConventions { normal: NormalEncoding::Xyz { multiply: 0.0, add: 0.0 }, ..Default::default() };
        let e = refusal(&FrameInputs { conventions: zero, ..inputs() });
        assert!(e.contains("FrameInputs::conventions"), "{e}");

        let mut small = inputs();
        small.normal.extent = [32, 32];
        assert!(refusal(&small).contains("FrameInputs::normal is 32x32, smaller than the render size 64x32"));
        // A corner of larger images passes, within the maximum.
        let corner = FrameInputs { render_size: Some([32, 16]), ..small };
        let screen = check_inputs(&corner, Some([40, 16])).unwrap();
        assert_eq!((screen.size, screen.alloc), ([32, 16], [40, 16]));
        let e = check_inputs(&corner, Some([40, 15])).expect_err("past the maximum").to_string();
        assert!(e.contains("render_size 32x16 exceeds CoreSettings::max_render_size 40x15"), "{e}");
    }
}
