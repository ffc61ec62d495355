//! Command recording for passes: the thin, checked wrappers over the
//! `vkCmd*` calls a pass issues inside its step.

use super::context::Gpu;
use super::pipeline::{Bind, DescriptorArena, Pipeline};
use super::resources::{Buffer, Image};
use crate::error::Result;
use ash::vk;

/// Handed to a pass while it records one step.
pub struct Recorder<'r> {
    pub gpu: &'r Gpu,
    pub cmd: vk::CommandBuffer,
    pub(crate) arena: &'r mut DescriptorArena,
}

/// A colour attachment cleared to `clear` at the start of rendering.
pub struct ColorTarget<'a> {
    pub image: &'a Image,
    pub clear: [f32; 4],
}

impl<'r> Recorder<'r> {
    pub fn new(gpu: &'r Gpu, cmd: vk::CommandBuffer, arena: &'r mut DescriptorArena) -> Self {
        Recorder { gpu, cmd, arena }
    }

    /// Binds a pipeline, a descriptor set of `binds` and push constants.
    pub fn bind(&mut self, pipeline: &Pipeline, binds: &[Bind], push: &[u8]) -> Result<()> {
        self.arena.bind(self.cmd, pipeline, binds, push)
    }

    pub fn dispatch(&mut self, groups: [u32; 3]) {
        // SAFETY: a compute pipeline and its set were bound by `bind`.
        unsafe { self.gpu.device.cmd_dispatch(self.cmd, groups[0], groups[1], groups[2]) };
    }

    /// Enough groups of `local` threads to cover `size`.
    pub fn dispatch_cover(&mut self, size: [u32; 3], local: [u32; 3]) {
        self.dispatch([0, 1, 2].map(|i| size[i].div_ceil(local[i])));
    }

    /// Begins dynamic rendering into `colors` (+ depth cleared to 1), with a
    /// viewport and scissor covering the targets.
    pub fn begin_rendering(&mut self, colors: &[ColorTarget], depth: Option<&Image>) {
        let extent = colors.first().map(|c| c.image.desc.extent).or(depth.map(|d| d.desc.extent)).unwrap_or([1, 1, 1]);
        let (w, h) = (extent[0], extent[1]);
        let color_infos: Vec<_> = colors
            .iter()
            .map(|c| {
                vk::RenderingAttachmentInfo::default()
                    .image_view(c.image.view)
                    .image_layout(vk::ImageLayout::ATTACHMENT_OPTIMAL)
                    .load_op(vk::AttachmentLoadOp::CLEAR)
                    .store_op(vk::AttachmentStoreOp::STORE)
                    .clear_value(vk::ClearValue { color: vk::ClearColorValue { float32: c.clear } })
            })
            .collect();
        let depth_info = depth.map(|d| {
            vk::RenderingAttachmentInfo::default()
                .image_view(d.view)
                .image_layout(vk::ImageLayout::ATTACHMENT_OPTIMAL)
                .load_op(vk::AttachmentLoadOp::CLEAR)
                .store_op(vk::AttachmentStoreOp::STORE)
                .clear_value(vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 1.0, stencil: 0 } })
        });
        let area = vk::Rect2D { offset: vk::Offset2D { x: 0, y: 0 }, extent: vk::Extent2D { width: w, height: h } };
        let mut info = vk::RenderingInfo::default().render_area(area).layer_count(1).color_attachments(&color_infos);
        if let Some(d) = depth_info.as_ref() {
            info = info.depth_attachment(d);
        }
        // Flipped viewport (negative height) so +Y is up in clip space, as in GL/glTF.
        let viewport =
            vk::Viewport { x: 0.0, y: h as f32, width: w as f32, height: -(h as f32), min_depth: 0.0, max_depth: 1.0 };
        // SAFETY: `cmd` is recording outside rendering; attachments are in the
        // layouts named above (the graph transitioned them before this step).
        unsafe {
            self.gpu.device.cmd_begin_rendering(self.cmd, &info);
            self.gpu.device.cmd_set_viewport(self.cmd, 0, &[viewport]);
            self.gpu.device.cmd_set_scissor(self.cmd, 0, &[area]);
        }
    }

    /// Begins rendering with no attachments over `size` pixels, viewport not
    /// flipped: framebuffer (x, y) = clip ((x, y) + 1) / 2 · size.
    pub fn begin_rendering_empty(&mut self, size: [u32; 2]) {
        let area = vk::Rect2D {
            offset: vk::Offset2D { x: 0, y: 0 },
            extent: vk::Extent2D { width: size[0], height: size[1] },
        };
        let info = vk::RenderingInfo::default().render_area(area).layer_count(1);
        let viewport = vk::Viewport {
            x: 0.0,
            y: 0.0,
            width: size[0] as f32,
            height: size[1] as f32,
            min_depth: 0.0,
            max_depth: 1.0,
        };
        // SAFETY: `cmd` is recording outside rendering; no attachments to transition.
        unsafe {
            self.gpu.device.cmd_begin_rendering(self.cmd, &info);
            self.gpu.device.cmd_set_viewport(self.cmd, 0, &[viewport]);
            self.gpu.device.cmd_set_scissor(self.cmd, 0, &[area]);
        }
    }

    pub fn end_rendering(&mut self) {
        // SAFETY: paired with `begin_rendering`.
        unsafe { self.gpu.device.cmd_end_rendering(self.cmd) };
    }

    pub fn bind_geometry(&mut self, vertices: &Buffer, indices: &Buffer, index_type: vk::IndexType) {
        // SAFETY: both buffers were created with vertex/index usage.
        unsafe {
            self.gpu.device.cmd_bind_vertex_buffers(self.cmd, 0, &[vertices.raw], &[0]);
            self.gpu.device.cmd_bind_index_buffer(self.cmd, indices.raw, 0, index_type);
        }
    }

    /// Pushes `bytes` to `pipeline`'s push range, which they must fill
    /// exactly (an error otherwise, in every build: a shorter push leaves
    /// constants undefined, a longer one is invalid usage).
    pub fn push(&mut self, pipeline: &Pipeline, bytes: &[u8]) -> Result<()> {
        if bytes.len() as u32 != pipeline.push_size {
            return Err(crate::error::Error::Shader(format!(
                "{}: its push-constant block is {} bytes, the pass pushes {}",
                pipeline.shaders,
                pipeline.push_size,
                bytes.len()
            )));
        }
        if bytes.is_empty() {
            return Ok(());
        }
        // SAFETY: the layout declares a push range of `pipeline.push_size`
        // bytes for ALL stages, which `bytes` fills exactly (checked).
        unsafe { self.gpu.device.cmd_push_constants(self.cmd, pipeline.layout, vk::ShaderStageFlags::ALL, 0, bytes) };
        Ok(())
    }

    pub fn draw_indexed(&mut self, index_count: u32, first_index: u32, vertex_offset: i32) {
        // SAFETY: geometry and pipeline are bound; ranges come from the scene's own tables.
        unsafe { self.gpu.device.cmd_draw_indexed(self.cmd, index_count, 1, first_index, vertex_offset, 0) };
    }

    /// Copies mip `level` of `image` (in TRANSFER_SRC_OPTIMAL) into `buffer`, tightly packed.
    pub fn copy_image_to_buffer(&mut self, image: &Image, level: u32, buffer: &Buffer) {
        let e = image.desc.mip_extent(level);
        let region = vk::BufferImageCopy::default()
            .image_subresource(layers(image, level))
            .image_extent(vk::Extent3D { width: e[0], height: e[1], depth: e[2] });
        // SAFETY: the graph put the image in TRANSFER_SRC_OPTIMAL; callers size the buffer.
        unsafe {
            self.gpu.device.cmd_copy_image_to_buffer(
                self.cmd,
                image.raw,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                buffer.raw,
                &[region],
            )
        };
    }

    /// Writes `data` at byte `offset` of `buffer` from the command buffer
    /// itself (the bytes are copied when recorded), in chunks of the 64 KiB
    /// vkCmdUpdateBuffer takes. Offset and length are multiples of 4.
    pub fn update_buffer(&mut self, buffer: &Buffer, offset: u64, data: &[u8]) {
        assert!(offset.is_multiple_of(4) && data.len().is_multiple_of(4), "update_buffer: 4-byte aligned ranges only");
        for (i, chunk) in data.chunks(65536).enumerate() {
            let at = offset + (i * 65536) as u64;
            assert!(at + chunk.len() as u64 <= buffer.size, "update_buffer: past the end of {}", buffer.name);
            // SAFETY: the range lies in the buffer (asserted), which has
            // TRANSFER_DST usage (graph-declared TransferWrite).
            unsafe { self.gpu.device.cmd_update_buffer(self.cmd, buffer.raw, at, chunk) };
        }
    }

    /// Copies boxes of mip 0 of `src` (TRANSFER_SRC_OPTIMAL) onto the same
    /// texels of mip 0 of `dst` (TRANSFER_DST_OPTIMAL); both have `src`'s
    /// format and extent. Each box is (first texel, extent); they must not
    /// overlap.
    pub fn copy_image(&mut self, src: &Image, dst: &Image, boxes: &[([u32; 3], [u32; 3])]) {
        assert!(src.desc.extent == dst.desc.extent, "copy_image: unlike images");
        let regions: Vec<_> = boxes.iter().map(|&(at, extent)| (at, at, extent)).collect();
        self.copy_image_regions(src, dst, &regions);
    }

    /// Copies boxes of mip 0 of `src` (TRANSFER_SRC_OPTIMAL) into mip 0 of
    /// `dst` (TRANSFER_DST_OPTIMAL, same format, any extent): each region is
    /// (first texel in `src`, first texel in `dst`, extent), inside both.
    pub fn copy_image_regions(&mut self, src: &Image, dst: &Image, regions: &[([u32; 3], [u32; 3], [u32; 3])]) {
        assert!(src.desc.format == dst.desc.format, "copy_image: unlike formats");
        let layers = layers(src, 0);
        let offset = |at: [u32; 3]| vk::Offset3D { x: at[0] as i32, y: at[1] as i32, z: at[2] as i32 };
        let regions: Vec<vk::ImageCopy> = regions
            .iter()
            .map(|&(from, to, [w, h, d])| {
                let inside = |at: [u32; 3], image: &Image| (0..3).all(|a| at[a] + [w, h, d][a] <= image.desc.extent[a]);
                assert!(inside(from, src) && inside(to, dst), "copy_image: box past the image");
                vk::ImageCopy::default()
                    .src_subresource(layers)
                    .dst_subresource(layers)
                    .src_offset(offset(from))
                    .dst_offset(offset(to))
                    .extent(vk::Extent3D { width: w, height: h, depth: d })
            })
            .collect();
        // SAFETY: same format, boxes inside both (asserted); the graph put
        // both images in these layouts.
        unsafe {
            self.gpu.device.cmd_copy_image(
                self.cmd,
                src.raw,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                dst.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &regions,
            )
        };
    }

    /// Copies `src` (TRANSFER_SRC_OPTIMAL) onto `dst` (TRANSFER_DST_OPTIMAL),
    /// both single-level 2D images of one size: a blit, so that the formats
    /// may order their channels differently (RGBA display image, BGRA
    /// swapchain image); nearest filtering at 1:1 copies texels exactly.
    pub fn blit_image(&mut self, src: &Image, dst: &Image) {
        let [w, h, _] = src.desc.extent;
        let layers = layers(src, 0);
        let corners = [vk::Offset3D { x: 0, y: 0, z: 0 }, vk::Offset3D { x: w as i32, y: h as i32, z: 1 }];
        let region = vk::ImageBlit::default()
            .src_subresource(layers)
            .src_offsets(corners)
            .dst_subresource(layers)
            .dst_offsets(corners);
        debug_assert_eq!(src.desc.extent, dst.desc.extent);
        // SAFETY: the graph put the images in these layouts; callers pass
        // images of one size with TRANSFER_SRC / TRANSFER_DST usage.
        unsafe {
            self.gpu.device.cmd_blit_image(
                self.cmd,
                src.raw,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                dst.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
                vk::Filter::NEAREST,
            )
        };
    }

    pub fn fill_buffer(&mut self, buffer: &Buffer, value: u32) {
        // SAFETY: the buffer has TRANSFER_DST usage (graph-declared TransferWrite).
        unsafe { self.gpu.device.cmd_fill_buffer(self.cmd, buffer.raw, 0, vk::WHOLE_SIZE, value) };
    }

    pub fn clear_color(&mut self, image: &Image, mips: std::ops::Range<u32>, value: [f32; 4]) {
        let range = vk::ImageSubresourceRange {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            base_mip_level: mips.start,
            level_count: mips.end - mips.start,
            base_array_layer: 0,
            layer_count: 1,
        };
        // SAFETY: the graph put these mips in TRANSFER_DST_OPTIMAL.
        unsafe {
            self.gpu.device.cmd_clear_color_image(
                self.cmd,
                image.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &vk::ClearColorValue { float32: value },
                &[range],
            )
        };
    }
}

/// Mip `level` of `image`'s one layer, its whole aspect.
fn layers(image: &Image, level: u32) -> vk::ImageSubresourceLayers {
    vk::ImageSubresourceLayers {
        aspect_mask: image.desc.aspect(),
        mip_level: level,
        base_array_layer: 0,
        layer_count: 1,
    }
}
