//! `resolve` (compute): radiance = albedo/π · E on geometry (or E/π with
//! `--output-quantity irradiance`), the environment as background (A = 0);
//! E by `--method` (none, ao, bent-normal, multi), or a debug view.
//! Shader: `resolve.comp`.

use super::gbuffer::GBuffer;
use super::screen::Screen;
use super::tables::LightTable;
use crate::camera::View;
use crate::error::Result;
use crate::gpu::{vk, Gpu, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, ImageId, ImportState, PassKey, Queue, Stage};
use crate::occlusion::Method;
use crate::shaders::Shaders;

/// What the resolve writes: RGBA32F, storage (`FrameInputs::output`).
pub const HDR_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum, serde::Serialize))]
#[cfg_attr(feature = "cli", serde(rename_all = "lowercase"))]
/// What the resolve writes on geometry.
pub enum OutputQuantity {
    /// albedo/π · E (plus the sky where there is no geometry).
    #[default]
    Radiance,
    /// E/π: the radiance of a white Lambertian surface.
    Irradiance,
}

crate::push_block! {
    struct Push {
        ray_direction: [f32; 16],
        size: [u32; 4],
        set: [u32; 4],
        order: [u32; 4],
        gbuffer: [u32; 4],
    }
}
// The most push-constant bytes every device must offer.
const _: () = assert!(std::mem::size_of::<Push>() == 128);

/// What the resolve shows: the shaded image, or one intermediate (codes:
/// `VIEW_*` in src/shader_constants.rs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ResolveView {
    #[default]
    Shaded,
    Ao,
    Sector(u32),
    BentNormal,
    Lights,
}

impl ResolveView {
    fn codes(self) -> [u32; 2] {
        use crate::shader_constants::*;
        match self {
            ResolveView::Shaded => [VIEW_SHADED, 0],
            ResolveView::Ao => [VIEW_AO, 0],
            ResolveView::Sector(i) => [VIEW_SECTOR, i],
            ResolveView::BentNormal => [VIEW_BENT, 0],
            ResolveView::Lights => [VIEW_LIGHTS, 0],
        }
    }
}

/// Inputs of one resolve.
pub struct ResolveJob<'a> {
    pub gb: GBuffer,
    /// The classic irradiance map (baselines), or the N stacked sector maps (multi).
    pub maps: ImageId,
    pub map_tiles: u32,
    pub env: ImageId,
    /// Full-resolution visibility tiles (a 1×1 image of ones for `none`).
    pub visibility: ImageId,
    pub lights: &'a LightTable,
    /// Whether the extracted lights are added (else a host shades them).
    pub shade_lights: bool,
    pub method: Method,
    pub view: ResolveView,
    pub view_of: View,
    /// How the environment lies in the world (`EnvTables::world_from_map`):
    /// background rays read the map along its inverse.
    pub world_from_map: glam::Mat3,
    pub screen: Screen,
    pub quantity: OutputQuantity,
    /// Where to write (an imported storage image covering `screen.size`, a host's
    /// output); `None`: a transient of the frame.
    pub target: Option<ImageId>,
}

/// The format the resolve writes (`CoreSettings::output_format`): one
/// shader each (resolve.comp and its variants, which set the storage format).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(serde::Serialize))]
pub enum OutputFormat {
    /// RGBA32F: exact E/π (the CLI's, and the default).
    #[default]
    Rgba32f,
    /// RGBA16F: half the bytes; E/π to 2⁻¹⁰ relative (a device may round
    /// toward zero: lavapipe does).
    Rgba16f,
    /// B10G11R11_UFLOAT: a quarter of the bytes, no alpha (so no geometry
    /// mask); E/π to 2⁻⁶ (r, g) and 2⁻⁵ (b) relative, rounding toward zero.
    /// Needs the format's storage support on the device.
    B10g11r11,
}

impl OutputFormat {
    /// The Vulkan format of the output image.
    pub fn format(self) -> vk::Format {
        match self {
            OutputFormat::Rgba32f => HDR_FORMAT,
            OutputFormat::Rgba16f => vk::Format::R16G16B16A16_SFLOAT,
            OutputFormat::B10g11r11 => vk::Format::B10G11R11_UFLOAT_PACK32,
        }
    }

    fn shader(self) -> &'static str {
        match self {
            OutputFormat::Rgba32f => "resolve.comp",
            OutputFormat::Rgba16f => "resolve_rgba16f.comp",
            OutputFormat::B10g11r11 => "resolve_b10g11r11.comp",
        }
    }
}

pub struct ResolvePass {
    pipeline: Pipeline,
    format: OutputFormat,
}

impl ResolvePass {
    pub fn new(gpu: &Gpu, shaders: &Shaders, format: OutputFormat) -> Result<Self> {
        let storage = vk::FormatFeatureFlags::STORAGE_IMAGE;
        if !gpu.format_supports(format.format(), storage) {
            return Err(crate::error::Error::MissingFeature {
                device: gpu.info.name.clone(),
                what: format!("{:?} storage images (CoreSettings::output_format {format:?})", format.format()),
            });
        }
        Ok(ResolvePass { pipeline: Pipeline::compute(gpu, &shaders.get(format.shader())?)?, format })
    }

    /// The format the pass writes.
    pub fn output_format(&self) -> OutputFormat {
        self.format
    }

    pub fn add<'a>(&'a self, g: &mut FrameGraph<'a>, job: ResolveJob<'a>) -> ImageId {
        let size = job.screen.size;
        let format = self.format.format();
        let hdr = job.target.unwrap_or_else(|| g.transient_image("hdr", format, job.screen.extent(1), 1));
        // Only multi adds the extracted lights.
        let lights = if job.method == Method::Multi && job.shade_lights { job.lights.count } else { 0 };
        let [view, index] = job.view.codes();
        let push = Push {
            ray_direction: ray_into_map(&job).to_cols_array(),
            size: [size[0], size[1], (job.quantity == OutputQuantity::Irradiance) as u32, job.method.code()],
            set: [job.map_tiles, lights, view, index],
            order: [super::scattered_row_stride(size[1].div_ceil(self.pipeline.local_size[1])), 0, 0, 0],
            gbuffer: job.gb.conventions.push_words(),
        };
        let ResolveJob { gb, maps, env, visibility, .. } = job;
        let light_table = g.import_buffer("lights", &job.lights.buffer, ImportState::Ready);
        g.pass(PassKey::Resolve, Queue::Compute)
            .pipeline(&self.pipeline)
            .sample(gb.depth, SamplerKind::Nearest)
            .sample(gb.normal, SamplerKind::Nearest)
            .sample(gb.albedo, SamplerKind::Nearest)
            .sample(maps, SamplerKind::LatLong)
            .sample(env, SamplerKind::LatLong)
            .sample(visibility, SamplerKind::Nearest)
            .read(light_table, Access::UniformRead(Stage::Compute))
            .write(hdr, Access::StorageWrite(Stage::Compute))
            .dispatch(&push, [size[0], size[1], 1]);
        hdr
    }
}

/// Clip → ray direction in the environment map's frame: the view's ray
/// matrix turned by the inverse of the map's rotation (in f64, rounded
/// once), so the background reads the map with no rotation in the shader.
fn ray_into_map(job: &ResolveJob) -> glam::Mat4 {
    let map_from_world = glam::DMat4::from_mat3(job.world_from_map.as_dmat3().transpose());
    let m = map_from_world * job.view_of.ray_direction_matrix_f64();
    glam::Mat4::from_cols_array(&m.to_cols_array().map(|v| v as f32))
}
