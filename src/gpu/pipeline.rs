//! Pipelines and descriptor sets. A pipeline's descriptor set layout, push
//! constant size and workgroup size come from its SPIR-V (`reflect`), so the
//! shader is the one statement of its bindings; what a pass binds is checked
//! against it and a mismatch is an error naming both sides, never UB.

use super::context::Gpu;
use super::push::{check_push_layout, PushBlock};
use super::reflect::{self, DescriptorKind, PushMember, ReflectedBinding, Reflection};
use super::resources::{Buffer, Image, SamplerKind};
use crate::error::{Error, Result, VkContext};
use ash::vk;

/// The SPIR-V of one shader file, with the file name errors report.
#[derive(Clone, Debug)]
pub struct Spirv {
    pub name: String,
    pub words: Vec<u32>,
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

    pub fn kind(&self) -> DescriptorKind {
        match self {
            Bind::StorageImage(..) => DescriptorKind::StorageImage,
            Bind::Sampled(..) => DescriptorKind::CombinedImageSampler,
            Bind::StorageBuffer(_) => DescriptorKind::StorageBuffer,
            Bind::Uniform(_) => DescriptorKind::UniformBuffer,
        }
    }

    fn what(&self) -> &str {
        match self {
            Bind::StorageImage(i, _) | Bind::Sampled(i, _) => &i.name,
            Bind::StorageBuffer(b) | Bind::Uniform(b) => &b.name,
        }
    }
}

/// " `name`" where the SPIR-V kept the variable's name, else nothing.
pub fn named(name: &str) -> String {
    if name.is_empty() {
        String::new()
    } else {
        format!(" `{name}`")
    }
}

fn descriptor_type(kind: DescriptorKind) -> vk::DescriptorType {
    match kind {
        DescriptorKind::StorageImage => vk::DescriptorType::STORAGE_IMAGE,
        DescriptorKind::CombinedImageSampler => vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        DescriptorKind::StorageBuffer => vk::DescriptorType::STORAGE_BUFFER,
        DescriptorKind::UniformBuffer => vk::DescriptorType::UNIFORM_BUFFER,
    }
}

pub struct Pipeline {
    ctx: Gpu,
    pub raw: vk::Pipeline,
    pub layout: vk::PipelineLayout,
    pub set_layout: vk::DescriptorSetLayout,
    pub bind_point: vk::PipelineBindPoint,
    /// Set 0 as the shader declares it: binding `i` at index `i`.
    pub bindings: Vec<ReflectedBinding>,
    /// Bytes of the shader's push-constant block (0: none).
    pub push_size: u32,
    /// The block's members as the shader lays them out.
    pub push_members: Vec<PushMember>,
    /// Compute shaders' workgroup size ([1, 1, 1] for graphics).
    pub local_size: [u32; 3],
    pub name: String,
    /// The shader file(s), for errors.
    pub shaders: String,
}

/// Fixed-function state of a raster pipeline (dynamic rendering, no render pass).
pub struct GraphicsDesc<'a> {
    pub vertex: &'a Spirv,
    pub fragment: &'a Spirv,
    pub geometry: Option<&'a Spirv>,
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

/// Set 0 of a reflected shader as the layout: one descriptor per binding,
/// numbered 0..n in the order its pass declares them (the rule that lets a
/// pass bind by declaration order, so nothing restates the numbers).
fn set_zero(shaders: &str, r: &Reflection) -> Result<Vec<ReflectedBinding>> {
    let refuse = |what: String| Error::Shader(format!("{shaders}: {what}"));
    for (i, b) in r.bindings.iter().enumerate() {
        if b.set != 0 {
            return Err(refuse(format!(
                "binding {}{} is in set {}; dirocc's passes use set 0 only",
                b.binding,
                named(&b.name),
                b.set
            )));
        }
        if b.binding != i as u32 {
            let numbers: Vec<String> = r.bindings.iter().map(|b| b.binding.to_string()).collect();
            return Err(refuse(format!(
                "bindings must be numbered 0..{} in the order the pass declares them; found {} (binding {}{})",
                r.bindings.len(),
                numbers.join(", "),
                b.binding,
                named(&b.name)
            )));
        }
        if b.count != 1 {
            return Err(refuse(format!(
                "binding {}{} is an array of {}; passes bind single descriptors",
                b.binding,
                named(&b.name),
                b.count
            )));
        }
    }
    Ok(r.bindings.clone())
}

fn reflect_stages(stages: &[&Spirv]) -> Result<(String, Reflection)> {
    let names: Vec<&str> = stages.iter().map(|s| s.name.as_str()).collect();
    let names = names.join("+");
    let each = stages
        .iter()
        .map(|s| reflect::reflect(&s.words).map_err(|e| Error::Shader(format!("{}: unreadable SPIR-V: {e}", s.name))))
        .collect::<Result<Vec<_>>>()?;
    let mut merged = reflect::merge(&each).map_err(|e| Error::Shader(format!("{names}: {e}")))?;
    // `merge` leaves the workgroup size out (a raster pipeline has none);
    // a compute pipeline is its one stage.
    if let [one] = each.as_slice() {
        merged.local_size = one.local_size;
    }
    Ok((names, merged))
}

fn layouts(
    ctx: &Gpu,
    name: &str,
    bindings: &[ReflectedBinding],
    push_size: u32,
) -> Result<(vk::DescriptorSetLayout, vk::PipelineLayout)> {
    let b: Vec<_> = bindings
        .iter()
        .map(|r| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(r.binding)
                .descriptor_type(descriptor_type(r.kind))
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

/// What reflection says about a pipeline, before any Vulkan object exists.
struct Interface {
    shaders: String,
    bindings: Vec<ReflectedBinding>,
    push_size: u32,
    push_members: Vec<PushMember>,
    local_size: Option<[u32; 3]>,
}

impl Interface {
    fn of(ctx: &Gpu, stages: &[&Spirv]) -> Result<Interface> {
        let (shaders, r) = reflect_stages(stages)?;
        let bindings = set_zero(&shaders, &r)?;
        let push_size = r.push_constant_size.unwrap_or(0);
        let info = &ctx.info;
        check_limit(&info.name, &shaders, "push constants", push_size, info.max_push_constants_size)?;
        let shared = info.max_compute_shared_memory_size;
        check_limit(&info.name, &shaders, "workgroup (shared) memory", r.workgroup_bytes, shared)?;
        Ok(Interface { shaders, bindings, push_size, push_members: r.push_members, local_size: r.local_size })
    }
}

impl Pipeline {
    /// A compute pipeline named after its shader file (`resolve.comp` → `resolve`).
    pub fn compute(ctx: &Gpu, shader: &Spirv) -> Result<Pipeline> {
        let name = shader.name.rsplit_once('.').map(|(stem, _)| stem).unwrap_or(&shader.name).to_string();
        let name = name.as_str();
        let iface = Interface::of(ctx, &[shader])?;
        if iface.local_size.is_none() {
            return Err(Error::Shader(format!("{}: a compute shader without a workgroup size", shader.name)));
        }
        let (set_layout, layout) = layouts(ctx, name, &iface.bindings, iface.push_size)?;
        let module = shader_module(ctx, name, &shader.words)?;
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
        Pipeline::finish(ctx, name, raw, layouts, vk::PipelineBindPoint::COMPUTE, iface)
    }

    pub fn graphics(ctx: &Gpu, name: &str, desc: &GraphicsDesc) -> Result<Pipeline> {
        let mut stages = vec![desc.vertex, desc.fragment];
        stages.extend(desc.geometry);
        let iface = Interface::of(ctx, &stages)?;
        let (set_layout, layout) = layouts(ctx, name, &iface.bindings, iface.push_size)?;
        let mut modules = vec![
            (vk::ShaderStageFlags::VERTEX, shader_module(ctx, name, &desc.vertex.words)?),
            (vk::ShaderStageFlags::FRAGMENT, shader_module(ctx, name, &desc.fragment.words)?),
        ];
        if let Some(g) = desc.geometry {
            modules.push((vk::ShaderStageFlags::GEOMETRY, shader_module(ctx, name, &g.words)?));
        }
        let result = create_raster(ctx, desc, &modules, layout);
        for (_, m) in modules {
            unsafe { ctx.device.destroy_shader_module(m, None) };
        }
        let layouts = (set_layout, layout);
        let raw = result.map_err(|(_, e)| e).vk("vkCreateGraphicsPipelines");
        Pipeline::finish(ctx, name, raw, layouts, vk::PipelineBindPoint::GRAPHICS, iface)
    }
}

/// The raster pipeline of `modules` on `layout` with `desc`'s fixed-function
/// state, as `vkCreateGraphicsPipelines` returns it (the caller destroys the
/// modules and, on failure, the layouts).
fn create_raster(
    ctx: &Gpu,
    desc: &GraphicsDesc,
    modules: &[(vk::ShaderStageFlags, vk::ShaderModule)],
    layout: vk::PipelineLayout,
) -> std::result::Result<Vec<vk::Pipeline>, (Vec<vk::Pipeline>, vk::Result)> {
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
        .map(|&(location, format, offset)| vk::VertexInputAttributeDescription { location, binding: 0, format, offset })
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
    unsafe { ctx.device.create_graphics_pipelines(vk::PipelineCache::null(), &[info], None) }
}

impl Pipeline {
    /// Wraps a created pipeline, or releases the layouts if creation failed.
    fn finish(
        ctx: &Gpu,
        name: &str,
        raw: Result<Vec<vk::Pipeline>>,
        (set_layout, layout): (vk::DescriptorSetLayout, vk::PipelineLayout),
        bind_point: vk::PipelineBindPoint,
        iface: Interface,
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
            bindings: iface.bindings,
            push_size: iface.push_size,
            push_members: iface.push_members,
            // Raster pipelines have none; dispatches need a compute pipeline.
            local_size: iface.local_size.unwrap_or([1, 1, 1]),
            name: name.into(),
            shaders: iface.shaders,
        })
    }
}

/// Refuses shaders `name` that need `bytes` of `what` where `device`
/// offers `limit`, naming all four, instead of leaving it to pipeline
/// creation: push constants, and workgroup (shared) memory, of which
/// Vulkan guarantees only 16 KiB and the sector prefilter declares
/// 21 344 bytes.
fn check_limit(device: &str, name: &str, what: &str, bytes: u32, limit: u32) -> Result<()> {
    if bytes > limit {
        return Err(Error::MissingFeature {
            device: device.into(),
            what: format!("{bytes} bytes of {what} for {name} (limit {limit})"),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{check_interface, check_limit, Declared};
    use crate::gpu::reflect::{DescriptorKind, ImageDim, ReflectedBinding};

    fn storage_image(binding: u32, name: &str) -> ReflectedBinding {
        let kind = DescriptorKind::StorageImage;
        ReflectedBinding { set: 0, binding, kind, name: name.into(), dim: Some(ImageDim::D2), count: 1 }
    }

    /// Where the SPIR-V keeps a binding's name and the pass names the
    /// binding, the two must agree; stripped names leave the kind check.
    #[test]
    fn binding_names_are_compared_where_both_sides_have_one() {
        let kind = DescriptorKind::StorageImage;
        let pass =
            |a, b| [Declared { resource: "hdr", kind, name: a }, Declared { resource: "display", kind, name: b }];
        let named = [storage_image(0, "hdr"), storage_image(1, "display")];
        check_interface(&named, &pass(Some("hdr"), Some("display"))).unwrap();
        check_interface(&named, &pass(None, None)).unwrap();
        let e = check_interface(&named, &pass(Some("display"), Some("hdr"))).unwrap_err();
        assert!(e.contains("binding 0 is `hdr` in the shader; the pass binds `hdr` there as `display`"), "{e}");
        let stripped = [storage_image(0, ""), storage_image(1, "")];
        check_interface(&stripped, &pass(Some("display"), Some("hdr"))).unwrap();
    }
    use crate::gpu::reflect::reflect;

    /// The sector prefilter declares more shared memory than Vulkan's
    /// guaranteed 16 KiB: a device offering only that is refused by name.
    #[test]
    fn a_device_with_too_little_shared_memory_is_refused_by_name() {
        // The committed SPIR-V (crate::shaders is a layer above this one).
        let words = crate::shader_source::committed_words("env_sectors.comp");
        let bytes = reflect(&words).unwrap().workgroup_bytes;
        assert!(bytes > 16384 && bytes <= 32768, "env_sectors: {bytes} bytes of shared memory");
        let check = |limit| check_limit("small GPU", "env_sectors", "workgroup (shared) memory", bytes, limit);
        let e = check(16384).unwrap_err().to_string();
        assert!(e.contains("small GPU") && e.contains("env_sectors") && e.contains(&bytes.to_string()), "{e}");
        assert!(e.contains("16384"), "{e}");
        check(32768).unwrap();
    }
}

impl Pipeline {
    /// Refuses a push-constant block `P` whose size or member offsets are
    /// not the shader's (names too, where the SPIR-V kept them); the error
    /// names the shader, `P` and both layouts.
    pub fn check_push<P: PushBlock>(&self) -> std::result::Result<(), String> {
        let size = std::mem::size_of::<P>() as u32;
        check_push_layout(&self.shaders, P::type_name(), P::FIELDS, size, &self.push_members, self.push_size)
    }

    /// Refuses a bind list that does not match the shader's bindings, naming
    /// the shader, the binding and both sides' types.
    pub fn check_binds(&self, binds: &[Bind]) -> Result<()> {
        let declared: Vec<Declared> =
            binds.iter().map(|b| Declared { resource: b.what(), kind: b.kind(), name: None }).collect();
        self.check_interface(&declared).map_err(|what| Error::Shader(format!("{}: {what}", self.shaders)))
    }

    /// The one comparison of what a pass binds, in binding order, with the
    /// shader's reflected bindings; the error says what differs (the caller
    /// adds where).
    pub fn check_interface(&self, declared: &[Declared]) -> std::result::Result<(), String> {
        check_interface(&self.bindings, declared)
    }
}

/// A descriptor a pass binds: the resource, as what, and (optionally) the
/// shader's name for the binding.
#[derive(Clone, Copy, Debug)]
pub struct Declared<'a> {
    pub resource: &'a str,
    pub kind: DescriptorKind,
    pub name: Option<&'a str>,
}

/// `declared` against the shader's `bindings`: same count, same kind at
/// every position, and the same name where the SPIR-V kept one and the
/// pass named the binding.
fn check_interface(bindings: &[ReflectedBinding], declared: &[Declared]) -> std::result::Result<(), String> {
    for (i, &Declared { resource: name, kind, name: binding }) in declared.iter().enumerate() {
        match bindings.get(i) {
            Some(r) if r.kind == kind => match binding {
                Some(b) if !r.name.is_empty() && r.name != b => {
                    return Err(format!(
                        "binding {i} is `{}` in the shader; the pass binds `{name}` there as `{b}`",
                        r.name
                    ))
                }
                _ => {}
            },
            Some(r) => {
                return Err(format!(
                    "binding {i}{} is a {} in the shader; the pass binds `{name}` there as a {kind}",
                    named(&r.name),
                    r.kind
                ))
            }
            None => {
                return Err(format!(
                    "the pass binds {} resources, the shader declares {} bindings (0..{}); \
                         `{name}` ({kind}) has no binding {i}",
                    declared.len(),
                    bindings.len(),
                    bindings.len()
                ))
            }
        }
    }
    match bindings.get(declared.len()) {
        Some(r) => Err(format!(
            "binding {}{} ({}) is bound by nothing: the pass declares {} descriptor uses",
            r.binding,
            named(&r.name),
            r.kind,
            declared.len()
        )),
        None => Ok(()),
    }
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
        pipeline.check_binds(binds)?;
        if push.len() as u32 != pipeline.push_size {
            return Err(Error::Shader(format!(
                "{}: its push-constant block is {} bytes, the pass pushes {}",
                pipeline.shaders,
                pipeline.push_size,
                push.len()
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
                    .descriptor_type(descriptor_type(b.kind()));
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
