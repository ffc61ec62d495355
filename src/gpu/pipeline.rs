//! Pipelines and descriptor sets. A pipeline knows its binding kinds, so a
//! pass binds resources by position and a mismatch is an error, not UB.

use super::context::Gpu;
use super::resources::{Buffer, Image, SamplerKind};
use crate::error::{Error, Result, VkContext};
use ash::vk;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BindingKind {
    StorageImage,
    SampledImage,
    StorageBuffer,
    UniformBuffer,
}

impl BindingKind {
    fn descriptor_type(self) -> vk::DescriptorType {
        match self {
            BindingKind::StorageImage => vk::DescriptorType::STORAGE_IMAGE,
            BindingKind::SampledImage => vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            BindingKind::StorageBuffer => vk::DescriptorType::STORAGE_BUFFER,
            BindingKind::UniformBuffer => vk::DescriptorType::UNIFORM_BUFFER,
        }
    }
}

/// A resource bound at binding `i` of set 0, in declaration order.
pub enum Bind<'a> {
    /// One mip level as a storage image (layout GENERAL).
    StorageImage(&'a Image, u32),
    /// Every mip level, sampled (layout READ_ONLY_OPTIMAL).
    Sampled(&'a Image, SamplerKind),
    StorageBuffer(&'a Buffer),
    Uniform(&'a Buffer),
}

impl<'a> Bind<'a> {
    /// A copy of the binding (the resources stay borrowed).
    pub fn clone_ref(&self) -> Bind<'a> {
        match *self {
            Bind::StorageImage(i, m) => Bind::StorageImage(i, m),
            Bind::Sampled(i, s) => Bind::Sampled(i, s),
            Bind::StorageBuffer(b) => Bind::StorageBuffer(b),
            Bind::Uniform(b) => Bind::Uniform(b),
        }
    }

    fn kind(&self) -> BindingKind {
        match self {
            Bind::StorageImage(..) => BindingKind::StorageImage,
            Bind::Sampled(..) => BindingKind::SampledImage,
            Bind::StorageBuffer(_) => BindingKind::StorageBuffer,
            Bind::Uniform(_) => BindingKind::UniformBuffer,
        }
    }
}

pub struct Pipeline {
    ctx: Gpu,
    pub raw: vk::Pipeline,
    pub layout: vk::PipelineLayout,
    pub set_layout: vk::DescriptorSetLayout,
    pub bind_point: vk::PipelineBindPoint,
    pub bindings: Vec<BindingKind>,
    pub push_size: u32,
    pub name: String,
}

/// Fixed-function state of a raster pipeline (dynamic rendering, no render pass).
pub struct GraphicsDesc<'a> {
    pub vertex: &'a [u32],
    pub fragment: &'a [u32],
    pub geometry: Option<&'a [u32]>,
    pub vertex_stride: u32,
    /// `(location, format, offset)` of each vertex attribute in binding 0.
    pub attributes: &'a [(u32, vk::Format, u32)],
    pub color_formats: &'a [vk::Format],
    pub depth_format: Option<vk::Format>,
    pub cull: vk::CullModeFlags,
    /// Hardware conservative rasterization (VK_EXT_conservative_rasterization),
    /// overestimating, with this extra size in pixels.
    pub conservative: Option<f32>,
}

fn shader_module(ctx: &Gpu, name: &str, code: &[u32]) -> Result<vk::ShaderModule> {
    let info = vk::ShaderModuleCreateInfo::default().code(code);
    // SAFETY: `code` is SPIR-V produced by shaderc (validated by the compiler).
    let m = unsafe { ctx.device.create_shader_module(&info, None) }.vk("vkCreateShaderModule")?;
    ctx.name(m, name);
    Ok(m)
}

fn layouts(
    ctx: &Gpu,
    name: &str,
    bindings: &[BindingKind],
    push_size: u32,
) -> Result<(vk::DescriptorSetLayout, vk::PipelineLayout)> {
    let b: Vec<_> = bindings
        .iter()
        .enumerate()
        .map(|(i, k)| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(i as u32)
                .descriptor_type(k.descriptor_type())
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::ALL)
        })
        .collect();
    let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&b);
    // SAFETY: valid device and create info.
    let set_layout =
        unsafe { ctx.device.create_descriptor_set_layout(&info, None) }.vk("vkCreateDescriptorSetLayout")?;
    ctx.name(set_layout, name);
    let ranges = [vk::PushConstantRange { stage_flags: vk::ShaderStageFlags::ALL, offset: 0, size: push_size }];
    let sets = [set_layout];
    let mut info = vk::PipelineLayoutCreateInfo::default().set_layouts(&sets);
    if push_size > 0 {
        info = info.push_constant_ranges(&ranges);
    }
    let layout = unsafe { ctx.device.create_pipeline_layout(&info, None) }.vk("vkCreatePipelineLayout")?;
    ctx.name(layout, name);
    Ok((set_layout, layout))
}

impl Pipeline {
    pub fn compute(ctx: &Gpu, name: &str, code: &[u32], bindings: &[BindingKind], push_size: u32) -> Result<Pipeline> {
        check_push(ctx, name, push_size)?;
        let (set_layout, layout) = layouts(ctx, name, bindings, push_size)?;
        let module = shader_module(ctx, name, code)?;
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module)
            .name(c"main");
        let info = vk::ComputePipelineCreateInfo::default().stage(stage).layout(layout);
        // SAFETY: module and layout are valid; the module is destroyed after creation.
        let result = unsafe { ctx.device.create_compute_pipelines(vk::PipelineCache::null(), &[info], None) };
        unsafe { ctx.device.destroy_shader_module(module, None) };
        let layouts = (set_layout, layout);
        let raw = result.map_err(|(_, e)| e).vk("vkCreateComputePipelines");
        Pipeline::finish(ctx, name, raw, layouts, vk::PipelineBindPoint::COMPUTE, bindings, push_size)
    }

    pub fn graphics(
        ctx: &Gpu,
        name: &str,
        desc: &GraphicsDesc,
        bindings: &[BindingKind],
        push_size: u32,
    ) -> Result<Pipeline> {
        check_push(ctx, name, push_size)?;
        let (set_layout, layout) = layouts(ctx, name, bindings, push_size)?;
        let mut modules = vec![
            (vk::ShaderStageFlags::VERTEX, shader_module(ctx, name, desc.vertex)?),
            (vk::ShaderStageFlags::FRAGMENT, shader_module(ctx, name, desc.fragment)?),
        ];
        if let Some(g) = desc.geometry {
            modules.push((vk::ShaderStageFlags::GEOMETRY, shader_module(ctx, name, g)?));
        }
        let stages: Vec<_> = modules
            .iter()
            .map(|(s, m)| vk::PipelineShaderStageCreateInfo::default().stage(*s).module(*m).name(c"main"))
            .collect();
        let vb = [vk::VertexInputBindingDescription {
            binding: 0,
            stride: desc.vertex_stride,
            input_rate: vk::VertexInputRate::VERTEX,
        }];
        let attrs: Vec<_> = desc
            .attributes
            .iter()
            .map(|&(location, format, offset)| vk::VertexInputAttributeDescription {
                location,
                binding: 0,
                format,
                offset,
            })
            .collect();
        let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
            .vertex_binding_descriptions(&vb)
            .vertex_attribute_descriptions(&attrs);
        let input = vk::PipelineInputAssemblyStateCreateInfo::default().topology(vk::PrimitiveTopology::TRIANGLE_LIST);
        let viewport = vk::PipelineViewportStateCreateInfo::default().viewport_count(1).scissor_count(1);
        let mut conservative = vk::PipelineRasterizationConservativeStateCreateInfoEXT::default()
            .conservative_rasterization_mode(vk::ConservativeRasterizationModeEXT::OVERESTIMATE)
            .extra_primitive_overestimation_size(desc.conservative.unwrap_or(0.0));
        let mut raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(vk::PolygonMode::FILL)
            .cull_mode(desc.cull)
            .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
            .line_width(1.0);
        if desc.conservative.is_some() {
            raster = raster.push_next(&mut conservative);
        }
        let ms = vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(vk::SampleCountFlags::TYPE_1);
        let depth = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(desc.depth_format.is_some())
            .depth_write_enable(desc.depth_format.is_some())
            .depth_compare_op(vk::CompareOp::LESS);
        let blend: Vec<_> = desc
            .color_formats
            .iter()
            .map(|_| vk::PipelineColorBlendAttachmentState::default().color_write_mask(vk::ColorComponentFlags::RGBA))
            .collect();
        let blend_state = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend);
        let dyn_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dyn_states);
        let mut rendering = vk::PipelineRenderingCreateInfo::default()
            .color_attachment_formats(desc.color_formats)
            .depth_attachment_format(desc.depth_format.unwrap_or(vk::Format::UNDEFINED));
        let info = vk::GraphicsPipelineCreateInfo::default()
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&input)
            .viewport_state(&viewport)
            .rasterization_state(&raster)
            .multisample_state(&ms)
            .depth_stencil_state(&depth)
            .color_blend_state(&blend_state)
            .dynamic_state(&dynamic)
            .layout(layout)
            .push_next(&mut rendering);
        // SAFETY: every referenced state struct lives until the call returns.
        let result = unsafe { ctx.device.create_graphics_pipelines(vk::PipelineCache::null(), &[info], None) };
        for (_, m) in modules {
            unsafe { ctx.device.destroy_shader_module(m, None) };
        }
        let layouts = (set_layout, layout);
        let raw = result.map_err(|(_, e)| e).vk("vkCreateGraphicsPipelines");
        Pipeline::finish(ctx, name, raw, layouts, vk::PipelineBindPoint::GRAPHICS, bindings, push_size)
    }
}

impl Pipeline {
    /// Wraps a created pipeline, or releases the layouts if creation failed.
    fn finish(
        ctx: &Gpu,
        name: &str,
        raw: Result<Vec<vk::Pipeline>>,
        (set_layout, layout): (vk::DescriptorSetLayout, vk::PipelineLayout),
        bind_point: vk::PipelineBindPoint,
        bindings: &[BindingKind],
        push_size: u32,
    ) -> Result<Pipeline> {
        let raw = match raw {
            Ok(p) => p[0],
            Err(e) => {
                // SAFETY: the layouts were created for this pipeline only and never used.
                unsafe {
                    ctx.device.destroy_pipeline_layout(layout, None);
                    ctx.device.destroy_descriptor_set_layout(set_layout, None);
                }
                return Err(e);
            }
        };
        ctx.name(raw, name);
        Ok(Pipeline {
            ctx: ctx.clone(),
            raw,
            layout,
            set_layout,
            bind_point,
            bindings: bindings.to_vec(),
            push_size,
            name: name.into(),
        })
    }
}

fn check_push(ctx: &Gpu, name: &str, size: u32) -> Result<()> {
    if size > ctx.info.max_push_constants_size {
        return Err(Error::MissingFeature {
            device: ctx.info.name.clone(),
            what: format!("{size} bytes of push constants for {name} (limit {})", ctx.info.max_push_constants_size),
        });
    }
    Ok(())
}

impl Drop for Pipeline {
    fn drop(&mut self) {
        // SAFETY: pipelines are dropped after the frames that used them completed.
        unsafe {
            self.ctx.device.destroy_pipeline(self.raw, None);
            self.ctx.device.destroy_pipeline_layout(self.layout, None);
            self.ctx.device.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

/// Descriptor sets for one frame-in-flight slot, reset wholesale when the
/// slot is reused: sets live exactly one frame, so no per-set bookkeeping.
pub struct DescriptorArena {
    ctx: Gpu,
    pool: vk::DescriptorPool,
}

impl DescriptorArena {
    pub fn new(ctx: &Gpu) -> Result<DescriptorArena> {
        let sizes = [
            vk::DescriptorPoolSize { ty: vk::DescriptorType::STORAGE_IMAGE, descriptor_count: 1024 },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER, descriptor_count: 1024 },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::STORAGE_BUFFER, descriptor_count: 1024 },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: 256 },
        ];
        let info = vk::DescriptorPoolCreateInfo::default().max_sets(512).pool_sizes(&sizes);
        // SAFETY: valid device and create info.
        let pool = unsafe { ctx.device.create_descriptor_pool(&info, None) }.vk("vkCreateDescriptorPool")?;
        ctx.name(pool, "frame descriptors");
        Ok(DescriptorArena { ctx: ctx.clone(), pool })
    }

    /// Call only after the slot's fence was waited for.
    pub fn reset(&mut self) -> Result<()> {
        // SAFETY: no set from this pool is in use by pending work (slot fence waited).
        unsafe { self.ctx.device.reset_descriptor_pool(self.pool, vk::DescriptorPoolResetFlags::empty()) }
            .vk("vkResetDescriptorPool")
    }

    /// Binds `pipeline` and a fresh set holding `binds`, then pushes `push`.
    pub fn bind(&mut self, cmd: vk::CommandBuffer, pipeline: &Pipeline, binds: &[Bind], push: &[u8]) -> Result<()> {
        if binds.len() != pipeline.bindings.len() || binds.iter().zip(&pipeline.bindings).any(|(b, k)| b.kind() != *k) {
            return Err(Error::Invalid(format!(
                "pipeline {}: bindings {:?} do not match its layout {:?}",
                pipeline.name,
                binds.iter().map(|b| b.kind()).collect::<Vec<_>>(),
                pipeline.bindings
            )));
        }
        if push.len() as u32 != pipeline.push_size {
            return Err(Error::Invalid(format!(
                "pipeline {}: {} bytes of push constants, layout has {}",
                pipeline.name,
                push.len(),
                pipeline.push_size
            )));
        }
        let layouts = [pipeline.set_layout];
        let alloc = vk::DescriptorSetAllocateInfo::default().descriptor_pool(self.pool).set_layouts(&layouts);
        // SAFETY: pool and layout belong to this device.
        let set = unsafe { self.ctx.device.allocate_descriptor_sets(&alloc) }.vk("vkAllocateDescriptorSets")?[0];
        let mut image_infos = Vec::with_capacity(binds.len());
        let mut buffer_infos = Vec::with_capacity(binds.len());
        for b in binds {
            match b {
                Bind::StorageImage(img, mip) => image_infos.push(
                    vk::DescriptorImageInfo::default()
                        .image_view(img.mip_views[*mip as usize])
                        .image_layout(vk::ImageLayout::GENERAL),
                ),
                Bind::Sampled(img, s) => image_infos.push(
                    vk::DescriptorImageInfo::default()
                        .image_view(img.view)
                        .sampler(self.ctx.sampler(*s))
                        .image_layout(vk::ImageLayout::READ_ONLY_OPTIMAL),
                ),
                Bind::StorageBuffer(buf) | Bind::Uniform(buf) => {
                    buffer_infos.push(vk::DescriptorBufferInfo { buffer: buf.raw, offset: 0, range: vk::WHOLE_SIZE })
                }
            }
        }
        let (mut ii, mut bi) = (0, 0);
        let writes: Vec<_> = binds
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let w = vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(i as u32)
                    .descriptor_type(b.kind().descriptor_type());
                match b {
                    Bind::StorageImage(..) | Bind::Sampled(..) => {
                        ii += 1;
                        w.image_info(std::slice::from_ref(&image_infos[ii - 1]))
                    }
                    _ => {
                        bi += 1;
                        w.buffer_info(std::slice::from_ref(&buffer_infos[bi - 1]))
                    }
                }
            })
            .collect();
        // SAFETY: the set was just allocated; infos outlive the call; `cmd` is recording.
        unsafe {
            self.ctx.device.update_descriptor_sets(&writes, &[]);
            self.ctx.device.cmd_bind_pipeline(cmd, pipeline.bind_point, pipeline.raw);
            self.ctx.device.cmd_bind_descriptor_sets(cmd, pipeline.bind_point, pipeline.layout, 0, &[set], &[]);
            if !push.is_empty() {
                self.ctx.device.cmd_push_constants(cmd, pipeline.layout, vk::ShaderStageFlags::ALL, 0, push);
            }
        }
        Ok(())
    }
}

impl Drop for DescriptorArena {
    fn drop(&mut self) {
        // SAFETY: dropped with its frame slot, after the slot's fence was waited.
        unsafe { self.ctx.device.destroy_descriptor_pool(self.pool, None) };
    }
}
