//! A small host engine, written apart from dirocc's renderer, that records
//! dirocc's occlusion core into its own frames: its own instance, device,
//! allocator, G-buffer pass (its GLSL in examples/shaders/), frames in flight,
//! resizes and environment changes. Only `HostDevice` is handed over, and
//! only the crate root's public API is used (none of `dirocc::renderer`,
//! `dirocc::graph` or the `dirocc::gpu` wrappers).
//!
//! It needs only the lean library and its loaders:
//!
//!     cargo run --release --no-default-features --features loaders --example engine_integration -- --width 160 --height 90 \
//!         --validate --frames 3 --resize-at 2:128x72 [--no-position] [--env-at 1:assets/env/city.exr]
//!
//! The integration test includes this file as a module (`run_host`), so the
//! items only `main` uses carry `#[allow(dead_code)]`.

use ash::vk;
use dirocc::{
    Aabb, Camera, CoreSettings, DepthConvention, EnvMap, FrameInputs, FrameSettings, FrameTiming, GBufferConventions,
    Geometry, HostDevice, HostDraw, HostGeometry, HostImage, IndexWidth, Light, Method, NormalEncoding, OcclusionCore,
    OutputFormat, OutputQuantity, PositionFormat, Scene, SpecularOutput, View, SPECULAR_FORMAT, VISIBILITY_FORMAT,
};
use glam::{Mat3, Mat4, Vec3};
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme, Allocator, AllocatorCreateDesc};
use gpu_allocator::MemoryLocation;
use std::ffi::{c_void, CStr};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

type BoxError = Box<dyn std::error::Error>;

/// What the host renders, and how.
#[derive(Clone, Debug)]
pub struct HostOptions {
    /// A glTF path or `generated:N`; `None`: dirocc's default scene.
    pub scene: Option<PathBuf>,
    /// A lat-long EXR; `None`: `DEFAULT_ENV`, dirocc's default sky.
    pub env: Option<PathBuf>,
    pub size: [u32; 2],
    pub frames: u32,
    /// Switch to this size before frame K.
    pub resize_at: Option<(u32, [u32; 2])>,
    /// Switch to this environment before frame K.
    pub env_at: Option<(u32, PathBuf)>,
    /// Record frame K once, drop its command buffer unsubmitted
    /// (`OcclusionCore::discard`), then record it again.
    pub discard_at: Option<u32>,
    /// Whether the G-buffer writes world positions (else the core reconstructs them from depth).
    pub provide_position: bool,
    /// Hand the core this host's own vertex and index buffers and transforms
    /// (`Geometry::Host`) instead of the `Scene` (the core's upload helper).
    pub host_geometry: bool,
    /// Khronos validation with synchronization validation.
    pub validate: bool,
    pub method: Method,
    pub quantity: OutputQuantity,
    pub trace_factor: u32,
    pub voxels: u32,
    /// How this host's G-buffer stores depth and normals (told to the core
    /// as `FrameInputs::conventions`).
    pub gbuffer: GBufferStyle,
    /// Ask the core for its visibility tiles (`FrameInputs::visibility`);
    /// the last frame's, and its normals, are read back.
    pub export_visibility: bool,
    /// Ask the core for AO and the bent normal alone (`FrameInputs::ao_bent`);
    /// the last frame's is read back.
    pub export_ao_bent: bool,
    /// Shade the extracted lights here (`FrameInputs::host_shades_lights`).
    pub host_lights: bool,
    /// The core's output image format (`CoreSettings::output_format`).
    pub output_format: OutputFormat,
    /// Dynamic resolution: every image is made once at this size
    /// (`CoreSettings::max_render_size`) and each frame renders its
    /// top-left corner (`FrameInputs::render_size`); a resize reallocates
    /// nothing.
    pub max_size: Option<[u32; 2]>,
    /// Ask the core for specular occlusion at this roughness
    /// (`FrameInputs::specular`); the last frame's, and its positions, are read back.
    pub specular_roughness: Option<f32>,
    /// How the environment lies in this host's world
    /// (`OcclusionCore::set_environment_rotation`, after the core is made).
    pub env_rotation: Mat3,
}

/// The G-buffer formats and encodings this host can draw.
#[derive(Clone, Copy, Debug)]
pub struct GBufferStyle {
    pub depth_format: vk::Format,
    /// Reverse-Z: near at depth 1, cleared to 0, GREATER test.
    pub reverse_z: bool,
    pub normal_format: vk::Format,
    /// The normal's octahedral map in rg (else xyz in rgb).
    pub octahedral: bool,
}

impl Default for GBufferStyle {
    fn default() -> Self {
        GBufferStyle {
            depth_format: vk::Format::D32_SFLOAT,
            reverse_z: false,
            normal_format: vk::Format::R16G16B16A16_SFLOAT,
            octahedral: false,
        }
    }
}

impl GBufferStyle {
    fn conventions(&self) -> GBufferConventions {
        GBufferConventions {
            depth: if self.reverse_z { DepthConvention::Reversed } else { DepthConvention::Forward },
            normal: match self.octahedral {
                true => NormalEncoding::Octahedral { multiply: 1.0, add: 0.0 },
                false => NormalEncoding::default(),
            },
        }
    }

    /// The matrix the G-buffer is drawn with: depth d becomes 1 − d when reversed.
    fn view(&self, view: View) -> View {
        if !self.reverse_z {
            return view;
        }
        // z' = w − z in clip space.
        let flip = Mat4::from_cols(
            glam::Vec4::X,
            glam::Vec4::Y,
            glam::Vec4::new(0.0, 0.0, -1.0, 0.0),
            glam::Vec4::new(0.0, 0.0, 1.0, 1.0),
        );
        View { view_proj: flip * view.view_proj, eye: view.eye }
    }
}

impl Default for HostOptions {
    fn default() -> Self {
        HostOptions {
            scene: None,
            env: None,
            size: [320, 180],
            frames: 3,
            resize_at: None,
            env_at: None,
            discard_at: None,
            provide_position: true,
            host_geometry: false,
            validate: false,
            method: Method::default(),
            quantity: OutputQuantity::Irradiance,
            trace_factor: 2,
            voxels: 256,
            gbuffer: GBufferStyle::default(),
            export_visibility: false,
            host_lights: false,
            output_format: OutputFormat::default(),
            max_size: None,
            env_rotation: Mat3::IDENTITY,
            export_ao_bent: false,
            specular_roughness: None,
        }
    }
}

/// What a run leaves behind.
#[derive(Clone, Debug)]
pub struct HostOutput {
    /// The last frame's size.
    pub size: [u32; 2],
    /// The last frame's output (the core's image, decoded from its format;
    /// B10G11R11 has no alpha and reads A = 1), row-major, row 0 at the top.
    pub pixels: Vec<[f32; 4]>,
    /// Validation warnings and errors, from instance creation to instance destruction.
    pub validation_messages: Vec<String>,
    /// The core's timings of every completed frame.
    pub timings: Vec<FrameTiming>,
    /// With `export_visibility`: the last frame's visibility tiles (decoded
    /// snorm), its G-buffer normals (RGBA32F normal targets only) and the
    /// lights the core extracted.
    pub visibility: Option<Vec<[f32; 4]>>,
    /// The last frame's G-buffer normals (see `visibility`).
    pub normals: Option<Vec<[f32; 4]>>,
    /// The extracted lights the core shades (or the host, with `host_lights`).
    pub lights: Vec<Light>,
    /// Sectors the core traced (the lights' values follow theirs).
    pub sectors: u32,
    /// With `specular_roughness`: the last frame's (sector estimate,
    /// bent-cone baseline, 0, 0) and its G-buffer positions.
    pub specular: Option<Vec<[f32; 4]>>,
    pub positions: Option<Vec<[f32; 4]>>,
    /// With `export_ao_bent`: the last frame's (AO, bent normal), decoded snorm.
    pub ao_bent: Option<Vec<[f32; 4]>>,
    /// The camera's eye (world).
    pub eye: [f32; 3],
    /// After each frame: the images the core had made for its frames
    /// (`OcclusionCore::frame_image_allocations`).
    pub frame_image_allocations: Vec<u64>,
}

/// What this host adds when it shades the extracted lights itself
/// (`host_lights`, irradiance output): per pixel, Σ_l V_l · L_l ·
/// cap_irradiance(n · d_l, α_l) / π, the term the core's resolve leaves out,
/// from the exported visibility tiles and the G-buffer normals.
pub fn add_host_lights(out: &HostOutput) -> Result<Vec<[f32; 4]>, BoxError> {
    let (Some(visibility), Some(normals)) = (&out.visibility, &out.normals) else {
        return Err("host lights need the exported visibility and RGBA32F normals".into());
    };
    let n_pixels = out.pixels.len();
    let value = |pixel: usize, j: u32| {
        let (tile, channel) = (1 + j as usize / 4, j as usize % 4);
        visibility[tile * n_pixels + pixel][channel] as f64
    };
    let mut shaded = out.pixels.clone();
    for (p, px) in shaded.iter_mut().enumerate() {
        if px[3] == 0.0 {
            continue; // background: the environment, no lights
        }
        let n = glam::DVec3::from_array(normals[p].map(f64::from)[..3].try_into().expect("xyz")).normalize();
        for (l, light) in out.lights.iter().enumerate() {
            let v = value(p, out.sectors + l as u32);
            let e = dirocc::cap_irradiance(n.dot(glam::DVec3::from_array(light.direction)), light.half_angle());
            for (channel, radiance) in px.iter_mut().zip(light.radiance) {
                *channel += (v * e * radiance / std::f64::consts::PI) as f32;
            }
        }
    }
    Ok(shaded)
}

const FRAMES_IN_FLIGHT: usize = 2;
/// dirocc's default environment (the CLI's when no --env is given).
const DEFAULT_ENV: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/env/sky.exr");
const ALBEDO_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;
const POSITION_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;
/// The layout the G-buffer is handed to the core in, and left in by it.
const SAMPLED_LAYOUT: vk::ImageLayout = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";
const CONSERVATIVE_RASTER: &CStr = c"VK_EXT_conservative_rasterization";

// ---------------------------------------------------------------------------
// The Vulkan session: instance, messenger, device, queue, allocator.

/// Validation warnings and errors, filled by the messenger callback (which
/// may run on any thread the driver or layer chooses).
type MessageLog = Mutex<Vec<String>>;

struct Session {
    entry: ash::Entry,
    instance: ash::Instance,
    /// Present when validating: the messenger and object names.
    debug: Option<Debug>,
    /// Kept alive for as long as the messenger holds a pointer to it.
    log: Arc<MessageLog>,
    physical: vk::PhysicalDevice,
    device: ash::Device,
    queue_family: u32,
    queue: vk::Queue,
    conservative_rasterization: bool,
    /// Shared with the core; `None` only during teardown.
    allocator: Option<Arc<Mutex<Allocator>>>,
}

struct Debug {
    instance: ash::ext::debug_utils::Instance,
    messenger: vk::DebugUtilsMessengerEXT,
    device: Option<ash::ext::debug_utils::Device>,
}

/// # Safety
/// Called by the loader or a layer. `user_data` is the `MessageLog` that the
/// session's `Arc` keeps alive until after the messenger is destroyed.
unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _kind: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user_data: *mut c_void,
) -> vk::Bool32 {
    let counted = vk::DebugUtilsMessageSeverityFlagsEXT::WARNING | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR;
    if !severity.intersects(counted) || user_data.is_null() {
        return vk::FALSE;
    }
    // SAFETY: the layer passes a valid callback-data struct whose strings are
    // NUL-terminated or null for the duration of the call.
    let text = |p: *const std::ffi::c_char| {
        if p.is_null() {
            String::new()
        } else {
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    let (id, message) = if data.is_null() {
        (String::new(), String::from("(no message)"))
    } else {
        // SAFETY: non-null, valid for the call (see above).
        let d = unsafe { &*data };
        (text(d.p_message_id_name), text(d.p_message))
    };
    // SAFETY: see the function's safety note; the log outlives the messenger.
    let log = unsafe { &*(user_data as *const MessageLog) };
    // A poisoned lock still holds the messages; losing one would hide a failure.
    let mut messages = log.lock().unwrap_or_else(|e| e.into_inner());
    messages.push(format!("{severity:?} [{id}] {message}"));
    vk::FALSE
}

fn messenger_info(log: &Arc<MessageLog>) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR)
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(on_message))
        .user_data(Arc::as_ptr(log) as *mut c_void)
}

fn has_name(names: &[&CStr], wanted: &CStr) -> bool {
    names.contains(&wanted)
}

fn create_instance(entry: &ash::Entry, validate: bool, log: &Arc<MessageLog>) -> Result<ash::Instance, BoxError> {
    let app = vk::ApplicationInfo::default()
        .application_name(c"engine_integration")
        .engine_name(c"dirocc host example")
        .api_version(vk::API_VERSION_1_3);
    let mut layers = Vec::new();
    let mut extensions = Vec::new();
    if validate {
        // SAFETY: plain queries on a loaded entry.
        let available = unsafe { entry.enumerate_instance_layer_properties() }?;
        if !available.iter().any(|l| l.layer_name_as_c_str() == Ok(VALIDATION_LAYER)) {
            return Err("--validate: VK_LAYER_KHRONOS_validation is not installed".into());
        }
        layers.push(VALIDATION_LAYER.as_ptr());
        // SAFETY: as above.
        let exts = unsafe { entry.enumerate_instance_extension_properties(None) }?;
        let names: Vec<&CStr> = exts.iter().filter_map(|e| e.extension_name_as_c_str().ok()).collect();
        if !has_name(&names, ash::ext::debug_utils::NAME) {
            return Err("--validate: VK_EXT_debug_utils is missing (validation messages could not be read)".into());
        }
        extensions.push(ash::ext::debug_utils::NAME.as_ptr());
        // The layer provides VK_EXT_validation_features; newer layers want it
        // enabled when its struct is chained.
        // SAFETY: as above.
        let layer_exts = unsafe { entry.enumerate_instance_extension_properties(Some(VALIDATION_LAYER)) }?;
        let layer_names: Vec<&CStr> = layer_exts.iter().filter_map(|e| e.extension_name_as_c_str().ok()).collect();
        if has_name(&layer_names, ash::ext::validation_features::NAME) {
            extensions.push(ash::ext::validation_features::NAME.as_ptr());
        }
    }
    let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
    let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
    // Chained too, so messages from vkCreateInstance / vkDestroyInstance are caught.
    let mut messenger = messenger_info(log);
    let mut info = vk::InstanceCreateInfo::default()
        .application_info(&app)
        .enabled_layer_names(&layers)
        .enabled_extension_names(&extensions);
    if validate {
        info = info.push_next(&mut features).push_next(&mut messenger);
    }
    // SAFETY: every pointer in `info` refers to locals that outlive the call;
    // the messenger's user data is kept alive by the session (see `on_message`).
    Ok(unsafe { entry.create_instance(&info, None) }?)
}

/// The first discrete GPU, else the first device (lavapipe where it is the
/// only one): the CLI's default, so both render on the same device.
fn choose_physical(instance: &ash::Instance) -> Result<vk::PhysicalDevice, BoxError> {
    // SAFETY: valid instance.
    let devices = unsafe { instance.enumerate_physical_devices() }?;
    // SAFETY: each handle was just enumerated from this instance.
    let kind = |pd: vk::PhysicalDevice| unsafe { instance.get_physical_device_properties(pd) }.device_type;
    devices
        .iter()
        .copied()
        .find(|&pd| kind(pd) == vk::PhysicalDeviceType::DISCRETE_GPU)
        .or_else(|| devices.first().copied())
        .ok_or_else(|| "no Vulkan device".into())
}

/// A family with graphics, compute and timestamps: the core records both
/// kinds of work and times its passes.
fn choose_queue_family(instance: &ash::Instance, physical: vk::PhysicalDevice) -> Result<u32, BoxError> {
    // SAFETY: valid physical device.
    let families = unsafe { instance.get_physical_device_queue_family_properties(physical) };
    let wanted = vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE;
    families
        .iter()
        .position(|f| f.queue_flags.contains(wanted) && f.timestamp_valid_bits > 0)
        .map(|i| i as u32)
        .ok_or_else(|| "no queue family with graphics, compute and timestamps".into())
}

/// The device with what dirocc's passes need: Vulkan 1.3 with
/// synchronization2, dynamic rendering and maintenance4 (SPIR-V 1.6), the
/// core features its shaders use where supported, and conservative
/// rasterization where available. Returns whether the latter is enabled.
fn create_device(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    family: u32,
) -> Result<(ash::Device, bool), BoxError> {
    // SAFETY: valid physical device.
    let props = unsafe { instance.get_physical_device_properties(physical) };
    if vk::api_version_major(props.api_version) == 1 && vk::api_version_minor(props.api_version) < 3 {
        return Err("the device does not support Vulkan 1.3".into());
    }
    let mut have13 = vk::PhysicalDeviceVulkan13Features::default();
    let mut have = vk::PhysicalDeviceFeatures2::default().push_next(&mut have13);
    // SAFETY: valid physical device; the chained struct outlives the call.
    unsafe { instance.get_physical_device_features2(physical, &mut have) };
    let base = have.features;
    for (ok, name) in [
        (have13.synchronization2, "synchronization2"),
        (have13.dynamic_rendering, "dynamicRendering"),
        (have13.maintenance4, "maintenance4"),
    ] {
        if ok == vk::FALSE {
            return Err(format!("the device lacks the Vulkan 1.3 feature {name}").into());
        }
    }
    // SAFETY: valid physical device.
    let exts = unsafe { instance.enumerate_device_extension_properties(physical) }?;
    let conservative = exts.iter().any(|e| e.extension_name_as_c_str() == Ok(CONSERVATIVE_RASTER));
    let extensions = if conservative { vec![CONSERVATIVE_RASTER.as_ptr()] } else { vec![] };

    let mut enable13 =
        vk::PhysicalDeviceVulkan13Features::default().synchronization2(true).dynamic_rendering(true).maintenance4(true);
    // Each only where supported, like dirocc: its passes choose fallbacks.
    let core_features = vk::PhysicalDeviceFeatures::default()
        .geometry_shader(base.geometry_shader == vk::TRUE)
        .fragment_stores_and_atomics(base.fragment_stores_and_atomics == vk::TRUE)
        .shader_storage_image_write_without_format(base.shader_storage_image_write_without_format == vk::TRUE)
        .shader_storage_image_extended_formats(base.shader_storage_image_extended_formats == vk::TRUE);
    let mut enable = vk::PhysicalDeviceFeatures2::default().features(core_features).push_next(&mut enable13);
    let priorities = [1.0f32];
    let queues = [vk::DeviceQueueCreateInfo::default().queue_family_index(family).queue_priorities(&priorities)];
    let info = vk::DeviceCreateInfo::default()
        .queue_create_infos(&queues)
        .enabled_extension_names(&extensions)
        .push_next(&mut enable);
    // SAFETY: pointers refer to locals that outlive the call; every feature
    // and extension enabled was reported as supported above.
    let device = unsafe { instance.create_device(physical, &info, None) }?;
    Ok((device, conservative))
}

impl Session {
    fn new(validate: bool) -> Result<Session, BoxError> {
        // SAFETY: loads the system's Vulkan loader; failure is an error, not UB.
        let entry = unsafe { ash::Entry::load() }?;
        let log: Arc<MessageLog> = Arc::default();
        let instance = create_instance(&entry, validate, &log)?;
        let debug = match validate {
            true => {
                let di = ash::ext::debug_utils::Instance::new(&entry, &instance);
                // SAFETY: valid instance with debug utils; `log` outlives the messenger.
                match unsafe { di.create_debug_utils_messenger(&messenger_info(&log), None) } {
                    Ok(messenger) => Some(Debug { instance: di, messenger, device: None }),
                    Err(e) => {
                        // SAFETY: nothing else was created from the instance.
                        unsafe { instance.destroy_instance(None) };
                        return Err(e.into());
                    }
                }
            }
            false => None,
        };
        let destroy_instance = |debug: &Option<Debug>| {
            // SAFETY: no device exists any more; the messenger goes before its instance.
            unsafe {
                if let Some(d) = debug {
                    d.instance.destroy_debug_utils_messenger(d.messenger, None);
                }
                instance.destroy_instance(None);
            }
        };
        let opened = (|| -> Result<_, BoxError> {
            let physical = choose_physical(&instance)?;
            let family = choose_queue_family(&instance, physical)?;
            let (device, conservative) = create_device(&instance, physical, family)?;
            let allocator = Allocator::new(&AllocatorCreateDesc {
                instance: instance.clone(),
                device: device.clone(),
                physical_device: physical,
                debug_settings: Default::default(),
                buffer_device_address: false,
                allocation_sizes: Default::default(),
            });
            match allocator {
                Ok(a) => Ok((physical, family, device, conservative, a)),
                Err(e) => {
                    // SAFETY: nothing was created on the device yet.
                    unsafe { device.destroy_device(None) };
                    Err(e.into())
                }
            }
        })();
        let (physical, queue_family, device, conservative_rasterization, allocator) = match opened {
            Ok(o) => o,
            Err(e) => {
                destroy_instance(&debug);
                return Err(e);
            }
        };
        let mut debug = debug;
        if let Some(d) = &mut debug {
            d.device = Some(ash::ext::debug_utils::Device::new(&instance, &device));
        }
        // SAFETY: family `queue_family`, index 0 was requested at device creation.
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        Ok(Session {
            entry,
            instance,
            debug,
            log,
            physical,
            device,
            queue_family,
            queue,
            conservative_rasterization,
            allocator: Some(Arc::new(Mutex::new(allocator))),
        })
    }

    /// What the core is made on: the same instance, device, queue and allocator.
    fn host_device(&self) -> HostDevice {
        HostDevice {
            entry: self.entry.clone(),
            instance: self.instance.clone(),
            physical: self.physical,
            device: self.device.clone(),
            queue_family: self.queue_family,
            queue: self.queue,
            allocator: self.allocator.clone(),
            conservative_rasterization: self.conservative_rasterization,
        }
    }

    fn allocator(&self) -> Result<std::sync::MutexGuard<'_, Allocator>, BoxError> {
        let a = self.allocator.as_ref().ok_or("the allocator is gone (teardown)")?;
        a.lock().map_err(|_| "the allocator's lock is poisoned".into())
    }

    /// Names an object for validation messages (when validating).
    fn name<H: vk::Handle>(&self, handle: H, name: &str) {
        let Some(d) = self.debug.as_ref().and_then(|d| d.device.as_ref()) else { return };
        let Ok(name) = std::ffi::CString::new(name) else { return };
        let info = vk::DebugUtilsObjectNameInfoEXT::default().object_handle(handle).object_name(&name);
        // SAFETY: the handle belongs to this device; naming does not change it.
        let _ = unsafe { d.set_debug_utils_object_name(&info) };
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        // SAFETY: the engine's objects and the core are gone (`run_host`
        // destroys them first), so after the idle wait nothing uses the device.
        unsafe {
            let _ = self.device.device_wait_idle();
            // The allocator frees its memory blocks here, so it must go before the device.
            if let Some(a) = self.allocator.take() {
                if Arc::strong_count(&a) > 1 {
                    eprintln!("engine_integration: the allocator is still shared at teardown (a leak in the host)");
                }
                drop(a);
            }
            self.device.destroy_device(None);
            if let Some(d) = &self.debug {
                d.instance.destroy_debug_utils_messenger(d.messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

// ---------------------------------------------------------------------------
// Buffers and images through the shared allocator.

struct GpuBuffer {
    raw: vk::Buffer,
    allocation: Allocation,
}

struct GpuImage {
    raw: vk::Image,
    view: vk::ImageView,
    allocation: Allocation,
    format: vk::Format,
    extent: [u32; 2],
}

impl GpuImage {
    /// The image as the core sees it: in `layout` when its commands start.
    fn host(&self, layout: vk::ImageLayout, final_layout: vk::ImageLayout) -> HostImage {
        HostImage {
            image: self.raw,
            view: self.view,
            format: self.format,
            extent: self.extent,
            samples: vk::SampleCountFlags::TYPE_1,
            layout,
            final_layout,
        }
    }
}

impl Session {
    fn create_buffer(
        &self,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<GpuBuffer, BoxError> {
        let info = vk::BufferCreateInfo::default().size(size.max(16)).usage(usage);
        // SAFETY: valid device and create info.
        let raw = unsafe { self.device.create_buffer(&info, None) }?;
        // SAFETY: `raw` was just created on this device.
        let requirements = unsafe { self.device.get_buffer_memory_requirements(raw) };
        let desc = AllocationCreateDesc {
            name,
            requirements,
            location,
            linear: true,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        };
        let allocation = match self.allocator().and_then(|mut a| Ok(a.allocate(&desc)?)) {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: unbound, never used.
                unsafe { self.device.destroy_buffer(raw, None) };
                return Err(e);
            }
        };
        let buffer = GpuBuffer { raw, allocation };
        // SAFETY: the allocation satisfies `requirements` and is bound once.
        if let Err(e) =
            unsafe { self.device.bind_buffer_memory(raw, buffer.allocation.memory(), buffer.allocation.offset()) }
        {
            self.destroy_buffer(buffer);
            return Err(e.into());
        }
        self.name(raw, name);
        Ok(buffer)
    }

    /// A buffer the host writes once (static geometry): host-visible memory
    /// read by the GPU in place, which keeps this host short; a production
    /// engine would stage it into device-local memory.
    fn upload_buffer(&self, name: &str, bytes: &[u8], usage: vk::BufferUsageFlags) -> Result<GpuBuffer, BoxError> {
        let mut buffer = self.create_buffer(name, bytes.len() as u64, usage, MemoryLocation::CpuToGpu)?;
        match buffer.allocation.mapped_slice_mut() {
            Some(mapped) => {
                // Coherent memory (gpu-allocator asks for it): the submission makes the write visible.
                mapped[..bytes.len()].copy_from_slice(bytes);
                Ok(buffer)
            }
            None => {
                self.destroy_buffer(buffer);
                Err(format!("{name}: host-visible memory is not mapped").into())
            }
        }
    }

    fn destroy_buffer(&self, buffer: GpuBuffer) {
        // SAFETY: callers destroy buffers only once the GPU no longer uses them.
        unsafe { self.device.destroy_buffer(buffer.raw, None) };
        if let Ok(mut a) = self.allocator() {
            let _ = a.free(buffer.allocation);
        }
    }

    /// A single-level 2D image in device-local memory, and a view of it.
    fn create_image(
        &self,
        name: &str,
        format: vk::Format,
        extent: [u32; 2],
        usage: vk::ImageUsageFlags,
    ) -> Result<GpuImage, BoxError> {
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(format)
            .extent(vk::Extent3D { width: extent[0], height: extent[1], depth: 1 })
            .mip_levels(1)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(usage)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: valid device and create info.
        let raw = unsafe { self.device.create_image(&info, None) }?;
        // SAFETY: `raw` was just created on this device.
        let requirements = unsafe { self.device.get_image_memory_requirements(raw) };
        let desc = AllocationCreateDesc {
            name,
            requirements,
            location: MemoryLocation::GpuOnly,
            linear: false,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        };
        let allocation = match self.allocator().and_then(|mut a| Ok(a.allocate(&desc)?)) {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: unbound, never used.
                unsafe { self.device.destroy_image(raw, None) };
                return Err(e);
            }
        };
        let mut image = GpuImage { raw, view: vk::ImageView::null(), allocation, format, extent };
        let made = (|| -> Result<vk::ImageView, BoxError> {
            // SAFETY: the allocation satisfies `requirements` and is bound once.
            unsafe { self.device.bind_image_memory(raw, image.allocation.memory(), image.allocation.offset()) }?;
            let view = vk::ImageViewCreateInfo::default()
                .image(raw)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(format)
                .subresource_range(full_range(format).aspect_mask(view_aspect(format)));
            // SAFETY: the image is bound to memory; the view covers its one level and layer.
            Ok(unsafe { self.device.create_image_view(&view, None) }?)
        })();
        match made {
            Ok(view) => image.view = view,
            Err(e) => {
                self.destroy_image(image);
                return Err(e);
            }
        }
        self.name(raw, name);
        self.name(image.view, name);
        Ok(image)
    }

    fn destroy_image(&self, image: GpuImage) {
        // SAFETY: callers destroy images only once the GPU no longer uses them;
        // a null view (creation failed) is ignored by vkDestroyImageView.
        unsafe {
            self.device.destroy_image_view(image.view, None);
            self.device.destroy_image(image.raw, None);
        }
        if let Ok(mut a) = self.allocator() {
            let _ = a.free(image.allocation);
        }
    }
}

fn is_depth(format: vk::Format) -> bool {
    matches!(format, vk::Format::D32_SFLOAT | vk::Format::D24_UNORM_S8_UINT | vk::Format::D32_SFLOAT_S8_UINT)
}

/// Every aspect of the format (what a layout change covers).
fn aspect(format: vk::Format) -> vk::ImageAspectFlags {
    use vk::ImageAspectFlags as A;
    match format {
        vk::Format::D32_SFLOAT => A::DEPTH,
        f if is_depth(f) => A::DEPTH | A::STENCIL,
        _ => A::COLOR,
    }
}

/// The aspect a view names: the depth alone for a depth/stencil image (a
/// sampled view may name one aspect only, and the depth attachment needs no more).
fn view_aspect(format: vk::Format) -> vk::ImageAspectFlags {
    if is_depth(format) {
        vk::ImageAspectFlags::DEPTH
    } else {
        aspect(format)
    }
}

fn full_range(format: vk::Format) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange::default().aspect_mask(aspect(format)).level_count(1).layer_count(1)
}

// ---------------------------------------------------------------------------
// The G-buffer pass: the host's own shaders, pipeline and scene buffers.

/// Computes what dirocc's `gbuffer.vert` computes (so both G-buffers agree
/// to float rounding), with the instance data as instance-rate attributes
/// rather than a storage buffer: this pass needs no descriptor set.
const GBUFFER_VERT_SPV: &[u8] = include_bytes!("shaders/spirv/host_gbuffer.vert.spv");

/// Unit world normal on the side of its triangle the eye sees (the core
/// expects the side the camera sees), base colour, world position; w = 1
/// marks geometry.
const GBUFFER_FRAG_SPV: &[u8] = include_bytes!("shaders/spirv/host_gbuffer.frag.spv");

/// Push constants: view_proj (column-major), the eye, the normal encoding.
const PUSH_BYTES: u32 = 96;
/// Per vertex: position and normal, f32.
const VERTEX_STRIDE: u32 = 24;
/// Per instance: model, normal matrix (both mat4, column-major), base colour.
const INSTANCE_STRIDE: u32 = 144;

/// The host's shaders are GLSL files beside this example
/// (`examples/shaders/`), compiled ahead of time like dirocc's own
/// (`cargo run --release --features shader-compiler --example build_spirv`;
/// `tests/spirv.rs` checks them), so the example builds without a shader
/// compiler.
fn spirv_words(bytes: &[u8]) -> Result<Vec<u32>, BoxError> {
    Ok(ash::util::read_spv(&mut std::io::Cursor::new(bytes))?)
}

struct GBufferPipeline {
    layout: vk::PipelineLayout,
    pipeline: vk::Pipeline,
}

impl GBufferPipeline {
    fn new(s: &Session, style: &GBufferStyle) -> Result<GBufferPipeline, BoxError> {
        let vert = spirv_words(GBUFFER_VERT_SPV)?;
        let frag = spirv_words(GBUFFER_FRAG_SPV)?;
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT)
            .size(PUSH_BYTES)];
        let layout_info = vk::PipelineLayoutCreateInfo::default().push_constant_ranges(&ranges);
        // SAFETY: valid device and create info.
        let layout = unsafe { s.device.create_pipeline_layout(&layout_info, None) }?;
        let mut modules = Vec::new();
        let made = (|| -> Result<vk::Pipeline, BoxError> {
            for code in [&vert, &frag] {
                let info = vk::ShaderModuleCreateInfo::default().code(code);
                // SAFETY: `code` is SPIR-V for Vulkan 1.3 (build_spirv, checked by tests/spirv.rs).
                modules.push(unsafe { s.device.create_shader_module(&info, None) }?);
            }
            create_gbuffer_pipeline(s, layout, (modules[0], modules[1]), style)
        })();
        // SAFETY: modules are only needed while the pipeline is created.
        for m in modules {
            unsafe { s.device.destroy_shader_module(m, None) };
        }
        match made {
            Ok(pipeline) => {
                s.name(pipeline, "host gbuffer");
                Ok(GBufferPipeline { layout, pipeline })
            }
            Err(e) => {
                // SAFETY: no pipeline uses the layout.
                unsafe { s.device.destroy_pipeline_layout(layout, None) };
                Err(e)
            }
        }
    }

    fn destroy(self, s: &Session) {
        // SAFETY: called after the GPU went idle; nothing records with it any more.
        unsafe {
            s.device.destroy_pipeline(self.pipeline, None);
            s.device.destroy_pipeline_layout(self.layout, None);
        }
    }
}

fn create_gbuffer_pipeline(
    s: &Session,
    layout: vk::PipelineLayout,
    (vert, frag): (vk::ShaderModule, vk::ShaderModule),
    style: &GBufferStyle,
) -> Result<vk::Pipeline, BoxError> {
    let stages = [
        vk::PipelineShaderStageCreateInfo::default().stage(vk::ShaderStageFlags::VERTEX).module(vert).name(c"main"),
        vk::PipelineShaderStageCreateInfo::default().stage(vk::ShaderStageFlags::FRAGMENT).module(frag).name(c"main"),
    ];
    let bindings = [
        vk::VertexInputBindingDescription::default()
            .binding(0)
            .stride(VERTEX_STRIDE)
            .input_rate(vk::VertexInputRate::VERTEX),
        vk::VertexInputBindingDescription::default()
            .binding(1)
            .stride(INSTANCE_STRIDE)
            .input_rate(vk::VertexInputRate::INSTANCE),
    ];
    let attribute =
        |location, binding, format, offset| vk::VertexInputAttributeDescription { location, binding, format, offset };
    let rgb = vk::Format::R32G32B32_SFLOAT;
    let rgba = vk::Format::R32G32B32A32_SFLOAT;
    let mut attributes = vec![attribute(0, 0, rgb, 0), attribute(1, 0, rgb, 12)];
    // Two mat4s, one column (vec4) per location, then the colour.
    attributes.extend((0..9).map(|i| attribute(2 + i, 1, rgba, 16 * i)));
    let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
        .vertex_binding_descriptions(&bindings)
        .vertex_attribute_descriptions(&attributes);
    let input = vk::PipelineInputAssemblyStateCreateInfo::default().topology(vk::PrimitiveTopology::TRIANGLE_LIST);
    let viewport = vk::PipelineViewportStateCreateInfo::default().viewport_count(1).scissor_count(1);
    // Two-sided, like dirocc's: thin walls and planes are seen from both sides.
    let raster = vk::PipelineRasterizationStateCreateInfo::default()
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(vk::CullModeFlags::NONE)
        .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
        .line_width(1.0);
    let multisample =
        vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(vk::SampleCountFlags::TYPE_1);
    let depth = vk::PipelineDepthStencilStateCreateInfo::default()
        .depth_test_enable(true)
        .depth_write_enable(true)
        .depth_compare_op(if style.reverse_z { vk::CompareOp::GREATER } else { vk::CompareOp::LESS });
    let blend_attachments =
        [vk::PipelineColorBlendAttachmentState::default().color_write_mask(vk::ColorComponentFlags::RGBA); 3];
    let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
    let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
    let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
    let color_formats = [style.normal_format, ALBEDO_FORMAT, POSITION_FORMAT];
    // A depth/stencil image is attached by its depth alone: no stencil test.
    let mut rendering = vk::PipelineRenderingCreateInfo::default()
        .color_attachment_formats(&color_formats)
        .depth_attachment_format(style.depth_format);
    let info = vk::GraphicsPipelineCreateInfo::default()
        .stages(&stages)
        .vertex_input_state(&vertex_input)
        .input_assembly_state(&input)
        .viewport_state(&viewport)
        .rasterization_state(&raster)
        .multisample_state(&multisample)
        .depth_stencil_state(&depth)
        .color_blend_state(&blend)
        .dynamic_state(&dynamic)
        .layout(layout)
        .push_next(&mut rendering);
    // SAFETY: every pointer in `info` refers to locals that outlive the call;
    // the shader interfaces match the vertex input and the three colour targets.
    let pipelines =
        unsafe { s.device.create_graphics_pipelines(vk::PipelineCache::null(), &[info], None) }.map_err(|(_, e)| e)?;
    Ok(pipelines[0])
}

/// One instance's draw: its index range in the shared buffers and its row
/// in the instance buffer (the draw's firstInstance).
struct Draw {
    index_count: u32,
    first_index: u32,
    vertex_offset: i32,
    instance: u32,
}

/// The scene as this host draws it: every mesh in one vertex and one index
/// buffer, one instance row per drawn instance.
struct SceneBuffers {
    vertices: GpuBuffer,
    indices: GpuBuffer,
    instances: GpuBuffer,
    draws: Vec<Draw>,
    vertex_bytes: u64,
    index_bytes: u64,
}

/// The scene flattened for upload, in the scene's instance order (the depth
/// test keeps the first of equal depths, so the order is dirocc's).
#[derive(Default)]
struct FlatScene {
    /// Interleaved position and normal per vertex.
    vertices: Vec<f32>,
    indices: Vec<u32>,
    /// `INSTANCE_STRIDE` bytes per drawn instance.
    rows: Vec<f32>,
    draws: Vec<Draw>,
}

fn flatten_scene(scene: &Scene) -> Result<FlatScene, BoxError> {
    let mut flat = FlatScene::default();
    let mut ranges = Vec::new();
    for mesh in &scene.meshes {
        if mesh.normals.len() != mesh.positions.len() {
            return Err(format!("mesh {:?}: normals and positions differ in count", mesh.name).into());
        }
        let vertex_offset = i32::try_from(flat.vertices.len() / 6)?;
        ranges.push((flat.indices.len() as u32, mesh.indices.len() as u32, vertex_offset));
        for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
            flat.vertices.extend_from_slice(p);
            flat.vertices.extend_from_slice(n);
        }
        flat.indices.extend_from_slice(&mesh.indices);
    }
    for inst in &scene.instances {
        let &(first_index, index_count, vertex_offset) =
            ranges.get(inst.mesh).ok_or_else(|| format!("instance {:?}: no mesh {}", inst.name, inst.mesh))?;
        if index_count == 0 {
            continue;
        }
        // The full 4x4 inverse transpose, as dirocc's scene upload computes
        // it, so the shader's mat3 of it agrees to the bit.
        let normal_matrix: Mat4 = inst.transform.inverse().transpose();
        let instance = (flat.rows.len() / 36) as u32;
        flat.draws.push(Draw { index_count, first_index, vertex_offset, instance });
        flat.rows.extend_from_slice(&inst.transform.to_cols_array());
        flat.rows.extend_from_slice(&normal_matrix.to_cols_array());
        flat.rows.extend_from_slice(&inst.base_color);
    }
    Ok(flat)
}

impl SceneBuffers {
    fn upload(s: &Session, scene: &Scene) -> Result<SceneBuffers, BoxError> {
        let flat = flatten_scene(scene)?;
        use vk::BufferUsageFlags as U;
        let uploads: [(&str, &[u8], U); 3] = [
            ("host vertices", bytemuck::cast_slice(&flat.vertices), U::VERTEX_BUFFER),
            ("host indices", bytemuck::cast_slice(&flat.indices), U::INDEX_BUFFER),
            // Instance-rate vertex attributes.
            ("host instances", bytemuck::cast_slice(&flat.rows), U::VERTEX_BUFFER),
        ];
        let mut made = Vec::new();
        for (name, bytes, usage) in uploads {
            match s.upload_buffer(name, bytes, usage) {
                Ok(b) => made.push(b),
                Err(e) => {
                    made.into_iter().for_each(|b| s.destroy_buffer(b));
                    return Err(e);
                }
            }
        }
        let mut made = made.into_iter();
        let mut next = || made.next().expect("one buffer per upload");
        Ok(SceneBuffers {
            vertices: next(),
            indices: next(),
            instances: next(),
            draws: flat.draws,
            vertex_bytes: flat.vertices.len() as u64 * 4,
            index_bytes: flat.indices.len() as u64 * 4,
        })
    }

    fn destroy(self, s: &Session) {
        s.destroy_buffer(self.vertices);
        s.destroy_buffer(self.indices);
        s.destroy_buffer(self.instances);
    }
}

// ---------------------------------------------------------------------------
// Frames in flight.

/// One slot's images at one size: the G-buffer and the core's output.
struct Targets {
    /// What the images were made at.
    extent: [u32; 2],
    /// The frames' size: `extent`, or its top-left corner with `max_size`.
    render: [u32; 2],
    /// The visibility tiles the images were made for.
    tiles: u32,
    depth: GpuImage,
    normal: GpuImage,
    albedo: GpuImage,
    /// `None` with `--no-position`: the core reconstructs it from depth.
    position: Option<GpuImage>,
    output: GpuImage,
    /// With `export_visibility`: the core's visibility tiles.
    visibility: Option<GpuImage>,
    /// With `specular_roughness`: the core's specular occlusion.
    specular: Option<GpuImage>,
    /// With `export_ao_bent`: the core's AO and bent normal.
    ao_bent: Option<GpuImage>,
}

impl Targets {
    fn new(s: &Session, slot: usize, extent: [u32; 2], opts: &HostOptions, tiles: u32) -> Result<Targets, BoxError> {
        let size = extent;
        use vk::ImageUsageFlags as U;
        let with_position = opts.provide_position;
        let mut specs = vec![
            ("depth", opts.gbuffer.depth_format, U::DEPTH_STENCIL_ATTACHMENT | U::SAMPLED),
            // Copied out too when the host shades the lights from the exported visibility.
            ("normal", opts.gbuffer.normal_format, U::COLOR_ATTACHMENT | U::SAMPLED | U::TRANSFER_SRC),
            ("albedo", ALBEDO_FORMAT, U::COLOR_ATTACHMENT | U::SAMPLED),
            // Storage for the core's resolve; copied out on the last frame.
            ("output", opts.output_format.format(), U::STORAGE | U::TRANSFER_SRC),
        ];
        if with_position {
            specs.push(("position", POSITION_FORMAT, U::COLOR_ATTACHMENT | U::SAMPLED | U::TRANSFER_SRC));
        }
        let mut made = Vec::new();
        for (name, format, usage) in specs {
            match s.create_image(&format!("host {name} {slot}"), format, size, usage) {
                Ok(image) => made.push(image),
                Err(e) => {
                    made.into_iter().for_each(|i| s.destroy_image(i));
                    return Err(e);
                }
            }
        }
        let position = if with_position { made.pop() } else { None };
        let visibility = match opts.export_visibility {
            true => {
                // Sampled, as a host shading from it would.
                let usage = U::TRANSFER_DST | U::TRANSFER_SRC | U::SAMPLED;
                let name = format!("host visibility {slot}");
                match s.create_image(&name, VISIBILITY_FORMAT, [size[0], size[1] * tiles], usage) {
                    Ok(image) => Some(image),
                    Err(e) => {
                        made.into_iter().chain(position).for_each(|i| s.destroy_image(i));
                        return Err(e);
                    }
                }
            }
            false => None,
        };
        let specular = match opts.specular_roughness {
            Some(_) => match s.create_image(
                &format!("host specular {slot}"),
                SPECULAR_FORMAT,
                size,
                U::STORAGE | U::TRANSFER_SRC,
            ) {
                Ok(image) => Some(image),
                Err(e) => {
                    made.into_iter().chain(position).chain(visibility).for_each(|i| s.destroy_image(i));
                    return Err(e);
                }
            },
            None => None,
        };
        let ao_bent = match opts.export_ao_bent {
            true => match s.create_image(
                &format!("host ao {slot}"),
                VISIBILITY_FORMAT,
                size,
                U::TRANSFER_DST | U::TRANSFER_SRC | U::SAMPLED,
            ) {
                Ok(image) => Some(image),
                Err(e) => {
                    made.into_iter().chain(position).chain(visibility).chain(specular).for_each(|i| s.destroy_image(i));
                    return Err(e);
                }
            },
            false => None,
        };
        let mut made = made.into_iter();
        let mut next = || made.next().expect("one image per spec");
        let (depth, normal, albedo, output) = (next(), next(), next(), next());
        Ok(Targets {
            extent,
            render: extent,
            tiles,
            depth,
            normal,
            albedo,
            output,
            position,
            visibility,
            specular,
            ao_bent,
        })
    }

    fn destroy(self, s: &Session) {
        let images = [
            Some(self.depth),
            Some(self.normal),
            Some(self.albedo),
            self.position,
            Some(self.output),
            self.visibility,
            self.specular,
            self.ao_bent,
        ];
        for image in images {
            image.into_iter().for_each(|i| s.destroy_image(i));
        }
    }
}

/// A frame-in-flight slot: its commands, the fence its submission signals,
/// and the images its frames write (a frame in the other slot may still be
/// reading the other slot's).
struct Slot {
    pool: vk::CommandPool,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    targets: Option<Targets>,
}

impl Slot {
    fn new(s: &Session, index: usize) -> Result<Slot, BoxError> {
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(s.queue_family)
            .flags(vk::CommandPoolCreateFlags::TRANSIENT);
        // SAFETY: valid device and create info.
        let pool = unsafe { s.device.create_command_pool(&pool_info, None) }?;
        let made = (|| -> Result<(vk::CommandBuffer, vk::Fence), BoxError> {
            let alloc = vk::CommandBufferAllocateInfo::default()
                .command_pool(pool)
                .level(vk::CommandBufferLevel::PRIMARY)
                .command_buffer_count(1);
            // SAFETY: `pool` belongs to this device.
            let cmd = unsafe { s.device.allocate_command_buffers(&alloc) }?[0];
            // Signalled: the first wait on an unused slot returns at once.
            let fence_info = vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED);
            // SAFETY: valid device and create info.
            let fence = unsafe { s.device.create_fence(&fence_info, None) }?;
            Ok((cmd, fence))
        })();
        match made {
            Ok((cmd, fence)) => {
                s.name(cmd, &format!("host frame {index}"));
                Ok(Slot { pool, cmd, fence, targets: None })
            }
            Err(e) => {
                // SAFETY: nothing was submitted from the pool.
                unsafe { s.device.destroy_command_pool(pool, None) };
                Err(e)
            }
        }
    }

    fn wait(&self, s: &Session) -> Result<(), BoxError> {
        // SAFETY: the fence belongs to this device; it is signalled at creation
        // and reset only right before the submission that signals it.
        unsafe { s.device.wait_for_fences(&[self.fence], true, u64::MAX) }?;
        Ok(())
    }

    fn destroy(mut self, s: &Session) {
        if let Some(t) = self.targets.take() {
            t.destroy(s);
        }
        // SAFETY: called after the GPU went idle: neither the pool's command
        // buffer nor the fence is in use.
        unsafe {
            s.device.destroy_fence(self.fence, None);
            s.device.destroy_command_pool(self.pool, None);
        }
    }
}

/// Everything the host made on the device, destroyed by `destroy` whether
/// the run succeeded or not.
#[derive(Default)]
struct Engine {
    pipeline: Option<GBufferPipeline>,
    scene: Option<SceneBuffers>,
    slots: Vec<Slot>,
    /// Host-visible copies of the last frame's images.
    readback: Option<Readbacks>,
}

/// Where the last frame's images are copied: its output, and with
/// `export_visibility` its visibility tiles and normals.
struct Readbacks {
    output: GpuBuffer,
    visibility: Option<GpuBuffer>,
    normal: Option<GpuBuffer>,
    specular: Option<GpuBuffer>,
    position: Option<GpuBuffer>,
    ao_bent: Option<GpuBuffer>,
}

impl Engine {
    fn wait_all(&self, s: &Session) -> Result<(), BoxError> {
        self.slots.iter().try_for_each(|slot| slot.wait(s))
    }

    /// Frames of `size` in every slot: new images of that size, or, with
    /// `max_size`, the images made once at the maximum (new ones only for
    /// another visibility tile count). Waits for both slots before
    /// replacing images: a frame in flight may still read the old ones.
    fn resize(&mut self, s: &Session, size: [u32; 2], opts: &HostOptions, tiles: u32) -> Result<(), BoxError> {
        let extent = opts.max_size.unwrap_or(size);
        let keep = |t: &Option<Targets>| t.as_ref().is_some_and(|t| t.extent == extent && t.tiles == tiles);
        if !self.slots.iter().all(|slot| keep(&slot.targets)) {
            self.wait_all(s)?;
            for (i, slot) in self.slots.iter_mut().enumerate() {
                if let Some(old) = slot.targets.take() {
                    old.destroy(s);
                }
                slot.targets = Some(Targets::new(s, i, extent, opts, tiles)?);
            }
        }
        for t in self.slots.iter_mut().filter_map(|slot| slot.targets.as_mut()) {
            t.render = size;
        }
        Ok(())
    }

    fn destroy(&mut self, s: &Session) {
        // SAFETY: waits for every submission; what follows destroys only host objects.
        let _ = unsafe { s.device.device_wait_idle() };
        if let Some(p) = self.pipeline.take() {
            p.destroy(s);
        }
        if let Some(b) = self.scene.take() {
            b.destroy(s);
        }
        if let Some(r) = self.readback.take() {
            [Some(r.output), r.visibility, r.normal, r.specular, r.position, r.ao_bent]
                .into_iter()
                .flatten()
                .for_each(|b| s.destroy_buffer(b));
        }
        self.slots.drain(..).for_each(|slot| slot.destroy(s));
    }
}

// ---------------------------------------------------------------------------
// Recording.

fn image_barrier(
    image: &GpuImage,
    (src_stage, src_access, old_layout): (vk::PipelineStageFlags2, vk::AccessFlags2, vk::ImageLayout),
    (dst_stage, dst_access, new_layout): (vk::PipelineStageFlags2, vk::AccessFlags2, vk::ImageLayout),
) -> vk::ImageMemoryBarrier2<'static> {
    vk::ImageMemoryBarrier2::default()
        .src_stage_mask(src_stage)
        .src_access_mask(src_access)
        .old_layout(old_layout)
        .dst_stage_mask(dst_stage)
        .dst_access_mask(dst_access)
        .new_layout(new_layout)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image.raw)
        .subresource_range(full_range(image.format))
}

fn pipeline_barrier(
    s: &Session,
    cmd: vk::CommandBuffer,
    images: &[vk::ImageMemoryBarrier2],
    buffers: &[vk::BufferMemoryBarrier2],
) {
    let info = vk::DependencyInfo::default().image_memory_barriers(images).buffer_memory_barriers(buffers);
    // SAFETY: `cmd` is recording outside rendering; the barriers name this device's objects.
    unsafe { s.device.cmd_pipeline_barrier2(cmd, &info) };
}

/// G-buffer colour targets: the attachments with their clear values (zero:
/// w = 0 marks background), the position one left out (null view, writes
/// discarded) when the core reconstructs it.
fn color_attachments(t: &Targets) -> [vk::RenderingAttachmentInfo<'static>; 3] {
    let view = |image: Option<&GpuImage>| image.map(|i| i.view).unwrap_or(vk::ImageView::null());
    [Some(&t.normal), Some(&t.albedo), t.position.as_ref()].map(|image| {
        vk::RenderingAttachmentInfo::default()
            .image_view(view(image))
            .image_layout(vk::ImageLayout::ATTACHMENT_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::STORE)
            .clear_value(vk::ClearValue { color: vk::ClearColorValue { float32: [0.0; 4] } })
    })
}

/// The G-buffer images, colour first then depth.
fn gbuffer_images(t: &Targets) -> Vec<&GpuImage> {
    let mut images = vec![&t.normal, &t.albedo];
    images.extend(t.position.as_ref());
    images.push(&t.depth);
    images
}

/// UNDEFINED → attachment: the previous contents are discarded (every pixel
/// is cleared). The source scope covers everything earlier on the queue,
/// the core's reads of this slot's images two frames ago included.
fn begin_gbuffer_barriers(s: &Session, cmd: vk::CommandBuffer, t: &Targets) {
    use vk::{AccessFlags2 as A, PipelineStageFlags2 as P};
    let before = (P::ALL_COMMANDS, A::NONE, vk::ImageLayout::UNDEFINED);
    let barriers: Vec<_> = gbuffer_images(t)
        .into_iter()
        .map(|image| {
            let after = match is_depth(image.format) {
                true => (
                    P::EARLY_FRAGMENT_TESTS | P::LATE_FRAGMENT_TESTS,
                    A::DEPTH_STENCIL_ATTACHMENT_READ | A::DEPTH_STENCIL_ATTACHMENT_WRITE,
                    vk::ImageLayout::ATTACHMENT_OPTIMAL,
                ),
                false => (P::COLOR_ATTACHMENT_OUTPUT, A::COLOR_ATTACHMENT_WRITE, vk::ImageLayout::ATTACHMENT_OPTIMAL),
            };
            image_barrier(image, before, after)
        })
        .collect();
    pipeline_barrier(s, cmd, &barriers, &[]);
}

/// Attachment → SHADER_READ_ONLY_OPTIMAL, visible to the compute and
/// fragment shaders that sample it (the core adds its own barrier too: it
/// treats a host image as written by anything before).
fn end_gbuffer_barriers(s: &Session, cmd: vk::CommandBuffer, t: &Targets) {
    use vk::{AccessFlags2 as A, PipelineStageFlags2 as P};
    let after = (P::COMPUTE_SHADER | P::FRAGMENT_SHADER, A::SHADER_SAMPLED_READ, SAMPLED_LAYOUT);
    let barriers: Vec<_> = gbuffer_images(t)
        .into_iter()
        .map(|image| {
            let before = match is_depth(image.format) {
                true => (
                    P::EARLY_FRAGMENT_TESTS | P::LATE_FRAGMENT_TESTS,
                    A::DEPTH_STENCIL_ATTACHMENT_WRITE,
                    vk::ImageLayout::ATTACHMENT_OPTIMAL,
                ),
                false => (P::COLOR_ATTACHMENT_OUTPUT, A::COLOR_ATTACHMENT_WRITE, vk::ImageLayout::ATTACHMENT_OPTIMAL),
            };
            image_barrier(image, before, after)
        })
        .collect();
    pipeline_barrier(s, cmd, &barriers, &[]);
}

/// The G-buffer pass: clear, then every drawn instance with `view.view_proj`.
fn record_gbuffer(
    s: &Session,
    cmd: vk::CommandBuffer,
    t: &Targets,
    engine: &Engine,
    view: &View,
    style: &GBufferStyle,
) -> Result<(), BoxError> {
    let pipeline = engine.pipeline.as_ref().ok_or("no G-buffer pipeline")?;
    let scene = engine.scene.as_ref().ok_or("no scene buffers")?;
    let [w, h] = t.render;
    begin_gbuffer_barriers(s, cmd, t);
    let colors = color_attachments(t);
    let depth = vk::RenderingAttachmentInfo::default()
        .image_view(t.depth.view)
        .image_layout(vk::ImageLayout::ATTACHMENT_OPTIMAL)
        .load_op(vk::AttachmentLoadOp::CLEAR)
        .store_op(vk::AttachmentStoreOp::STORE)
        .clear_value(vk::ClearValue {
            depth_stencil: vk::ClearDepthStencilValue { depth: if style.reverse_z { 0.0 } else { 1.0 }, stencil: 0 },
        });
    let area = vk::Rect2D { offset: vk::Offset2D::default(), extent: vk::Extent2D { width: w, height: h } };
    let rendering = vk::RenderingInfo::default()
        .render_area(area)
        .layer_count(1)
        .color_attachments(&colors)
        .depth_attachment(&depth);
    // Flipped (negative height, as dirocc's): +Y up in clip space, pixel row 0 at NDC y = +1.
    let viewport =
        vk::Viewport { x: 0.0, y: h as f32, width: w as f32, height: -(h as f32), min_depth: 0.0, max_depth: 1.0 };
    let mut push = [0f32; 24];
    push[..16].copy_from_slice(&view.view_proj.to_cols_array());
    push[16..20].copy_from_slice(&view.eye.extend(1.0).to_array());
    push[20] = f32::from_bits(style.octahedral as u32);
    // SAFETY: `cmd` is recording outside rendering; the attachments were just
    // put in ATTACHMENT_OPTIMAL; the pipeline's formats match them; the push
    // range and the vertex/index buffers are those the pipeline declares; each
    // draw's ranges come from `flatten_scene` over the uploaded arrays.
    unsafe {
        s.device.cmd_begin_rendering(cmd, &rendering);
        s.device.cmd_set_viewport(cmd, 0, &[viewport]);
        s.device.cmd_set_scissor(cmd, 0, &[area]);
        s.device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline.pipeline);
        s.device.cmd_push_constants(
            cmd,
            pipeline.layout,
            vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
            0,
            bytemuck::cast_slice(&push),
        );
        s.device.cmd_bind_vertex_buffers(cmd, 0, &[scene.vertices.raw, scene.instances.raw], &[0, 0]);
        s.device.cmd_bind_index_buffer(cmd, scene.indices.raw, 0, vk::IndexType::UINT32);
        for d in &scene.draws {
            s.device.cmd_draw_indexed(cmd, d.index_count, 1, d.first_index, d.vertex_offset, d.instance);
        }
        s.device.cmd_end_rendering(cmd);
    }
    end_gbuffer_barriers(s, cmd, t);
    Ok(())
}

/// What the core gets this frame. The output is passed as UNDEFINED (its
/// old contents are not needed: the resolve writes every pixel) and handed
/// back in GENERAL.
fn frame_inputs(t: &Targets, view: View, opts: &HostOptions) -> FrameInputs {
    let sampled = |i: &GpuImage| i.host(SAMPLED_LAYOUT, SAMPLED_LAYOUT);
    FrameInputs {
        view,
        conventions: opts.gbuffer.conventions(),
        depth: sampled(&t.depth),
        normal: sampled(&t.normal),
        position: t.position.as_ref().map(sampled),
        albedo: Some(sampled(&t.albedo)),
        output: t.output.host(vk::ImageLayout::UNDEFINED, vk::ImageLayout::GENERAL),
        render_size: opts.max_size.map(|_| t.render),
        settings: FrameSettings {
            output_quantity: opts.quantity,
            trace_scale: 1.0 / opts.trace_factor as f32,
            ..FrameSettings::default()
        },
        visibility: t
            .visibility
            .as_ref()
            .map(|v| v.host(vk::ImageLayout::UNDEFINED, vk::ImageLayout::TRANSFER_SRC_OPTIMAL)),
        host_shades_lights: opts.host_lights,
        ao_bent: t.ao_bent.as_ref().map(|v| v.host(vk::ImageLayout::UNDEFINED, vk::ImageLayout::TRANSFER_SRC_OPTIMAL)),
        specular: t.specular.as_ref().zip(opts.specular_roughness).map(|(image, r)| SpecularOutput {
            output: image.host(vk::ImageLayout::UNDEFINED, vk::ImageLayout::GENERAL),
            roughness: None,
            constant_roughness: r,
        }),
    }
}

/// The last frame's images into the readback buffers.
fn record_readback(s: &Session, cmd: vk::CommandBuffer, t: &Targets, r: &Readbacks) {
    copy_out(s, cmd, &t.output, vk::ImageLayout::GENERAL, &r.output);
    if let (Some(image), Some(buffer)) = (&t.visibility, &r.visibility) {
        copy_out(s, cmd, image, vk::ImageLayout::TRANSFER_SRC_OPTIMAL, buffer);
    }
    if let Some(buffer) = &r.normal {
        copy_out(s, cmd, &t.normal, SAMPLED_LAYOUT, buffer);
    }
    if let (Some(image), Some(buffer)) = (&t.specular, &r.specular) {
        copy_out(s, cmd, image, vk::ImageLayout::GENERAL, buffer);
    }
    if let (Some(image), Some(buffer)) = (&t.position, &r.position) {
        copy_out(s, cmd, image, SAMPLED_LAYOUT, buffer);
    }
    if let (Some(image), Some(buffer)) = (&t.ao_bent, &r.ao_bent) {
        copy_out(s, cmd, image, vk::ImageLayout::TRANSFER_SRC_OPTIMAL, buffer);
    }
}

/// `image` (in `layout`, as the core handed it back) into `buffer`, made
/// visible to the host once the fence signals.
fn copy_out(s: &Session, cmd: vk::CommandBuffer, image: &GpuImage, layout: vk::ImageLayout, buffer: &GpuBuffer) {
    use vk::{AccessFlags2 as A, PipelineStageFlags2 as P};
    // The core's hand-back barrier ends in ALL_COMMANDS; chain from it.
    let to_copy = image_barrier(
        image,
        (P::ALL_COMMANDS, A::MEMORY_WRITE, layout),
        (P::COPY, A::TRANSFER_READ, vk::ImageLayout::TRANSFER_SRC_OPTIMAL),
    );
    pipeline_barrier(s, cmd, &[to_copy], &[]);
    let region = vk::BufferImageCopy::default()
        .image_subresource(
            vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(1),
        )
        .image_extent(vk::Extent3D { width: image.extent[0], height: image.extent[1], depth: 1 });
    // SAFETY: the image is in TRANSFER_SRC_OPTIMAL (barrier above); the buffer
    // holds its texels, tightly packed (row length 0).
    unsafe {
        s.device.cmd_copy_image_to_buffer(cmd, image.raw, vk::ImageLayout::TRANSFER_SRC_OPTIMAL, buffer.raw, &[region])
    };
    let to_host = vk::BufferMemoryBarrier2::default()
        .src_stage_mask(P::COPY)
        .src_access_mask(A::TRANSFER_WRITE)
        .dst_stage_mask(P::HOST)
        .dst_access_mask(A::HOST_READ)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .buffer(buffer.raw)
        .size(vk::WHOLE_SIZE);
    pipeline_barrier(s, cmd, &[], &[to_host]);
}

fn read_pixels(buffer: &GpuBuffer, size: [u32; 2]) -> Result<Vec<[f32; 4]>, BoxError> {
    let bytes = buffer.allocation.mapped_slice().ok_or("the readback buffer is not mapped")?;
    let n = size[0] as usize * size[1] as usize;
    let texel = |c: &[u8]| {
        let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
        [f(0), f(4), f(8), f(12)]
    };
    Ok(bytes.get(..n * 16).ok_or("the readback buffer is too small")?.chunks_exact(16).map(texel).collect())
}

/// The output image's texels in `format`, as floats.
fn read_output(buffer: &GpuBuffer, size: [u32; 2], format: OutputFormat) -> Result<Vec<[f32; 4]>, BoxError> {
    let bytes = buffer.allocation.mapped_slice().ok_or("the readback buffer is not mapped")?;
    let n = size[0] as usize * size[1] as usize;
    let texels = |size: usize| -> Result<std::slice::ChunksExact<'_, u8>, BoxError> {
        Ok(bytes.get(..n * size).ok_or("the readback buffer is too small")?.chunks_exact(size))
    };
    Ok(match format {
        OutputFormat::Rgba32f => return read_pixels(buffer, size),
        OutputFormat::Rgba16f => texels(8)?
            .map(|c| std::array::from_fn(|i| half_to_f32(u16::from_le_bytes([c[2 * i], c[2 * i + 1]]))))
            .collect(),
        OutputFormat::B10g11r11 => texels(4)?
            .map(|c| {
                let w = u32::from_le_bytes([c[0], c[1], c[2], c[3]]);
                [ufloat(w & 0x7ff, 6), ufloat((w >> 11) & 0x7ff, 6), ufloat(w >> 22, 5), 1.0]
            })
            .collect(),
    })
}

/// An IEEE half as f32.
fn half_to_f32(h: u16) -> f32 {
    let (sign, exp, mant) = ((h >> 15) as i32, ((h >> 10) & 0x1f) as i32, (h & 0x3ff) as f32);
    let magnitude = match exp {
        0 => mant / 1024.0 * 2f32.powi(-14),
        31 => f32::INFINITY,
        e => (1.0 + mant / 1024.0) * 2f32.powi(e - 15),
    };
    if sign == 1 {
        -magnitude
    } else {
        magnitude
    }
}

/// An unsigned small float (5 exponent bits, `mantissa_bits` mantissa bits) as f32.
fn ufloat(bits: u32, mantissa_bits: u32) -> f32 {
    let (exp, mant) = ((bits >> mantissa_bits) as i32, (bits & ((1 << mantissa_bits) - 1)) as f32);
    let one = (1u32 << mantissa_bits) as f32;
    match exp {
        0 => mant / one * 2f32.powi(-14),
        31 => f32::INFINITY,
        e => (1.0 + mant / one) * 2f32.powi(e - 15),
    }
}

/// RG32F texels as (r, g, 0, 0).
fn read_rg32f(buffer: &GpuBuffer, size: [u32; 2]) -> Result<Vec<[f32; 4]>, BoxError> {
    let bytes = buffer.allocation.mapped_slice().ok_or("the readback buffer is not mapped")?;
    let n = size[0] as usize * size[1] as usize;
    let texel = |c: &[u8]| {
        let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
        [f(0), f(4), 0.0, 0.0]
    };
    Ok(bytes.get(..n * 8).ok_or("the readback buffer is too small")?.chunks_exact(8).map(texel).collect())
}

/// RGBA16_SNORM texels as floats (−32768 reads as −1, like 32767's negative).
fn read_snorm(buffer: &GpuBuffer, size: [u32; 2]) -> Result<Vec<[f32; 4]>, BoxError> {
    let bytes = buffer.allocation.mapped_slice().ok_or("the readback buffer is not mapped")?;
    let n = size[0] as usize * size[1] as usize;
    let texel = |c: &[u8]| {
        let f = |i: usize| (i16::from_le_bytes([c[i], c[i + 1]]) as f32 / 32767.0).max(-1.0);
        [f(0), f(2), f(4), f(6)]
    };
    Ok(bytes.get(..n * 8).ok_or("the readback buffer is too small")?.chunks_exact(8).map(texel).collect())
}

/// Starts the slot's commands once its previous frame has completed.
fn begin_commands(s: &Session, slot: &Slot) -> Result<(), BoxError> {
    slot.wait(s)?;
    // SAFETY: the fence wait above means no command buffer of the pool is pending.
    unsafe { s.device.reset_command_pool(slot.pool, vk::CommandPoolResetFlags::empty()) }?;
    let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
    // SAFETY: the buffer was reset with its pool and is not pending.
    unsafe { s.device.begin_command_buffer(slot.cmd, &begin) }?;
    Ok(())
}

/// Ends and submits the slot's commands, signalling its fence.
fn submit(s: &Session, slot: &Slot) -> Result<(), BoxError> {
    // SAFETY: the buffer is recording, outside rendering.
    unsafe { s.device.end_command_buffer(slot.cmd) }?;
    let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(slot.cmd)];
    let submits = [vk::SubmitInfo2::default().command_buffer_infos(&cmds)];
    // SAFETY: the fence is signalled (waited on in `begin_commands`) and not
    // in use; it is reset only now, so an error while recording never leaves
    // an unsignalled fence that a later wait would hang on. The queue is used
    // from this thread only (the core's one-off uploads run inside its calls).
    unsafe {
        s.device.reset_fences(&[slot.fence])?;
        s.device.queue_submit2(s.queue, &submits, slot.fence)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// The run.

fn load_scene(opts: &HostOptions) -> Result<Scene, BoxError> {
    Ok(match &opts.scene {
        // `from_spec`, like the CLI: a glTF path or `generated:N`.
        Some(p) => Scene::from_spec(&p.to_string_lossy())?,
        None => Scene::default_scene(),
    })
}

/// The CLI's camera for `scene` with no camera flags (`Loaded::camera`): the
/// file's own camera if it has one, the default scene's fixed view, or a
/// view framing the bounds.
fn default_camera(scene: &Scene, is_default_scene: bool) -> Camera {
    let b = scene.bounds();
    let (min, max) = if b.is_empty() { (Vec3::splat(-1.0), Vec3::splat(1.0)) } else { (b.min, b.max) };
    let mut cam = Camera::framing(min, max);
    if let Some(v) = scene.view {
        let distance = (b.center() - v.eye).dot(v.forward).abs().max((max - min).length() * 0.1).max(1e-3);
        cam = Camera { eye: v.eye, target: v.eye + v.forward * distance, up: v.up, fov_y_deg: v.fov_y_deg };
    } else if is_default_scene {
        cam.eye = Vec3::new(2.8, 2.3, 4.4);
        cam.target = Vec3::new(0.0, 0.45, 0.2);
    }
    cam
}

fn check_options(opts: &HostOptions) -> Result<(), BoxError> {
    if opts.frames == 0 {
        return Err("--frames must be at least 1".into());
    }
    let sizes = std::iter::once(opts.size).chain(opts.resize_at.map(|r| r.1));
    // A size past --max-size is the core's to refuse (CoreSettings::max_render_size).
    if sizes.chain(opts.max_size).any(|[w, h]| w == 0 || h == 0) {
        return Err("sizes must be at least 1x1".into());
    }
    if let Some(k) = opts.discard_at.filter(|&k| k >= opts.frames) {
        return Err(format!("--discard-at {k}: only frames 0..{} are rendered", opts.frames).into());
    }
    if opts.host_lights && !(opts.export_visibility && opts.quantity == OutputQuantity::Irradiance) {
        return Err(
            "--host-lights shades from the exported visibility: add --export-visibility (irradiance output)".into()
        );
    }
    Ok(())
}

/// Waits for the GPU before the core is dropped, on every path out of
/// `render` (an error may leave frames in flight that use its resources).
struct IdleCore<'a> {
    core: OcclusionCore,
    device: &'a ash::Device,
}

impl Drop for IdleCore<'_> {
    fn drop(&mut self) {
        // SAFETY: valid device; waiting has no other effect.
        let _ = unsafe { self.device.device_wait_idle() };
    }
}

/// One frame in `slot`: the G-buffer, the core, the readback where the
/// engine has a readback buffer (the last frame), then the submission.
fn run_frame(
    s: &Session,
    engine: &Engine,
    core: &mut OcclusionCore,
    slot: usize,
    view: View,
    opts: &HostOptions,
) -> Result<(), BoxError> {
    let frame = &engine.slots[slot];
    let targets = frame.targets.as_ref().ok_or("slot without images")?;
    begin_commands(s, frame)?;
    record_gbuffer(s, frame.cmd, targets, engine, &view, &opts.gbuffer)?;
    core.record(frame.cmd, slot, &frame_inputs(targets, view, opts))?;
    if let Some(r) = &engine.readback {
        record_readback(s, frame.cmd, targets, r);
    }
    submit(s, frame)
}

/// Frame `index`'s commands recorded in `slot` and then dropped,
/// unsubmitted: the core is told (`discard`), and must refuse to discard the
/// same frame twice. Returns the timings of earlier frames the core had.
fn record_and_discard(
    s: &Session,
    engine: &Engine,
    core: &mut OcclusionCore,
    (slot, index): (usize, u64),
    view: View,
    opts: &HostOptions,
) -> Result<Vec<FrameTiming>, BoxError> {
    let frame = &engine.slots[slot];
    let targets = frame.targets.as_ref().ok_or("slot without images")?;
    begin_commands(s, frame)?;
    record_gbuffer(s, frame.cmd, targets, engine, &view, &opts.gbuffer)?;
    core.record(frame.cmd, slot, &frame_inputs(targets, view, opts))?;
    // SAFETY: the buffer is recording, outside rendering.
    unsafe { s.device.end_command_buffer(frame.cmd) }?;
    // Polling timings while a frame was recorded and never submitted
    // returns at once, without that frame.
    let earlier = core.take_timings()?;
    if earlier.iter().any(|t| t.index == index) {
        return Err(format!("the unsubmitted frame {index} reported timings").into());
    }
    // SAFETY: the buffer was never submitted, so nothing of the pool is pending.
    unsafe { s.device.reset_command_pool(frame.pool, vk::CommandPoolResetFlags::empty()) }?;
    core.discard(slot)?;
    if core.discard(slot).is_ok() {
        return Err("the core discarded the same frame twice".into());
    }
    Ok(earlier)
}

/// The top-left `size` corner of each of `tiles` images of `extent`
/// stacked vertically, stacked again.
fn crop(texels: Vec<[f32; 4]>, extent: [u32; 2], tiles: u32, size: [u32; 2]) -> Vec<[f32; 4]> {
    if extent == size {
        return texels;
    }
    let (ew, eh) = (extent[0] as usize, extent[1] as usize);
    let rows = (0..tiles as usize).flat_map(|k| (0..size[1] as usize).map(move |y| k * eh + y));
    rows.flat_map(|row| texels[row * ew..row * ew + size[0] as usize].to_vec()).collect()
}

/// This host's buffers as the core's geometry: the drawn instances (the
/// ones `flatten_scene` kept, in its order) with their transforms.
fn host_geometry(scene: &Scene, buffers: &SceneBuffers) -> HostGeometry {
    let drawn = scene.instances.iter().filter(|i| scene.meshes.get(i.mesh).is_some_and(|m| !m.indices.is_empty()));
    let draws = drawn
        .zip(&buffers.draws)
        .map(|(inst, d)| HostDraw {
            transform: inst.transform,
            first_index: d.first_index,
            index_count: d.index_count,
            vertex_offset: d.vertex_offset,
            // What a move re-voxelizes: only the boxes the draw covered and covers.
            bounds: Some(Aabb::from_points(scene.meshes[inst.mesh].positions.iter().map(|p| Vec3::from(*p)))),
            buffers: None,
        })
        .collect();
    HostGeometry {
        vertices: buffers.vertices.raw,
        vertex_bytes: buffers.vertex_bytes,
        // Interleaved position and normal: the position first.
        vertex_stride: VERTEX_STRIDE,
        position_offset: 0,
        position_format: PositionFormat::F32x3,
        indices: buffers.indices.raw,
        index_width: IndexWidth::U32,
        index_bytes: buffers.index_bytes,
        draws,
        bounds: scene.bounds(),
    }
}

/// The last frame's output; `validation_messages` are the caller's to fill.
fn render(s: &Session, engine: &mut Engine, opts: &HostOptions) -> Result<HostOutput, BoxError> {
    let scene = load_scene(opts)?;
    let env_path = opts.env.clone().unwrap_or_else(|| PathBuf::from(DEFAULT_ENV));
    let env = EnvMap::load_exr(&env_path)?;
    let camera = default_camera(&scene, opts.scene.is_none());

    engine.pipeline = Some(GBufferPipeline::new(s, &opts.gbuffer)?);
    engine.scene = Some(SceneBuffers::upload(s, &scene)?);
    for i in 0..FRAMES_IN_FLIGHT {
        engine.slots.push(Slot::new(s, i)?);
    }
    let settings = CoreSettings {
        method: opts.method,
        voxels: opts.voxels,
        frames_in_flight: FRAMES_IN_FLIGHT,
        output_format: opts.output_format,
        max_render_size: opts.max_size,
        ..Default::default()
    };
    let geometry = match (&engine.scene, opts.host_geometry) {
        (Some(buffers), true) => Geometry::Host(host_geometry(&scene, buffers)),
        _ => Geometry::Scene(&scene),
    };
    let core = OcclusionCore::new(s.host_device(), geometry, &env, settings)?;
    let mut core = IdleCore { core, device: &s.device };
    if opts.env_rotation != Mat3::IDENTITY {
        core.core.set_environment_rotation(opts.env_rotation)?;
    }

    let mut size = opts.size;
    engine.resize(s, size, opts, core.core.visibility_tiles())?;
    let mut timings = Vec::new();
    let mut allocations = Vec::new();
    for frame in 0..opts.frames {
        if let Some((_, new_size)) = opts.resize_at.filter(|r| r.0 == frame) {
            size = new_size;
            engine.resize(s, size, opts, core.core.visibility_tiles())?;
        }
        if let Some((_, path)) = opts.env_at.as_ref().filter(|e| e.0 == frame) {
            let env = EnvMap::load_exr(path)?;
            // The core's contract: none of its frames in flight.
            engine.wait_all(s)?;
            let tiles = core.core.visibility_tiles();
            core.core.set_environment(&env)?;
            if opts.export_visibility && core.core.visibility_tiles() != tiles {
                // Another light count: visibility images of the new height.
                engine.resize(s, size, opts, core.core.visibility_tiles())?;
            }
        }
        if frame + 1 == opts.frames {
            // Only the last frame is copied out: whole images, cropped below.
            let [ew, eh] = opts.max_size.unwrap_or(size);
            let pixels = ew as u64 * eh as u64;
            let usage = vk::BufferUsageFlags::TRANSFER_DST;
            let buffer = |name, bytes| s.create_buffer(name, bytes, usage, MemoryLocation::GpuToCpu);
            let texel_bytes = match opts.output_format {
                OutputFormat::Rgba32f => 16,
                OutputFormat::Rgba16f => 8,
                OutputFormat::B10g11r11 => 4,
            };
            let output = buffer("host readback", pixels * texel_bytes)?;
            let mut r =
                Readbacks { output, visibility: None, normal: None, specular: None, position: None, ao_bent: None };
            if opts.export_ao_bent {
                r.ao_bent = Some(buffer("host ao readback", pixels * 8)?);
            }
            if opts.specular_roughness.is_some() {
                r.specular = Some(buffer("host specular readback", pixels * 8)?);
                if opts.provide_position {
                    r.position = Some(buffer("host position readback", pixels * 16)?);
                }
            }
            if opts.export_visibility {
                let tiles = core.core.visibility_tiles() as u64;
                r.visibility = Some(buffer("host visibility readback", pixels * tiles * 8)?);
                if opts.gbuffer.normal_format == vk::Format::R32G32B32A32_SFLOAT {
                    r.normal = Some(buffer("host normal readback", pixels * 16)?);
                }
            }
            engine.readback = Some(r);
        }
        let slot = frame as usize % FRAMES_IN_FLIGHT;
        if opts.discard_at == Some(frame) {
            let dropped = (slot, frame as u64);
            timings.extend(record_and_discard(
                s,
                engine,
                &mut core.core,
                dropped,
                opts.gbuffer.view(camera.view(size)),
                opts,
            )?);
        }
        run_frame(s, engine, &mut core.core, slot, opts.gbuffer.view(camera.view(size)), opts)?;
        allocations.push(core.core.frame_image_allocations());
    }
    engine.wait_all(s)?;
    for i in 0..FRAMES_IN_FLIGHT {
        core.core.frame_completed(i)?;
    }
    timings.extend(core.core.take_timings()?);
    timings.sort_by_key(|t| t.index);
    let r = engine.readback.as_ref().ok_or("no readback")?;
    let extent = opts.max_size.unwrap_or(size);
    let pixels = crop(read_output(&r.output, extent, opts.output_format)?, extent, 1, size);
    let tiles = core.core.visibility_tiles();
    let visibility = match &r.visibility {
        Some(b) => Some(crop(read_snorm(b, [extent[0], extent[1] * tiles])?, extent, tiles, size)),
        None => None,
    };
    let normals = r.normal.as_ref().map(|b| read_pixels(b, extent)).transpose()?.map(|n| crop(n, extent, 1, size));
    let specular = r.specular.as_ref().map(|b| read_rg32f(b, extent)).transpose()?.map(|v| crop(v, extent, 1, size));
    let positions = r.position.as_ref().map(|b| read_pixels(b, extent)).transpose()?.map(|p| crop(p, extent, 1, size));
    let ao_bent = r.ao_bent.as_ref().map(|b| read_snorm(b, extent)).transpose()?.map(|v| crop(v, extent, 1, size));
    let lights = core.core.lights().to_vec();
    let sectors = core.core.traced_sectors();
    let eye = camera.eye.to_array();
    Ok(HostOutput {
        size,
        pixels,
        validation_messages: Vec::new(),
        timings,
        visibility,
        normals,
        lights,
        sectors,
        specular,
        positions,
        ao_bent,
        eye,
        frame_image_allocations: allocations,
    })
}

/// Opens a session, renders, tears everything down (the core before the
/// host's objects, those before the device), and returns the last frame.
pub fn run_host(opts: &HostOptions) -> Result<HostOutput, Box<dyn std::error::Error>> {
    check_options(opts)?;
    let session = Session::new(opts.validate)?;
    let mut engine = Engine::default();
    // The core lives inside `render` and is gone when it returns.
    let rendered = render(&session, &mut engine, opts);
    engine.destroy(&session);
    let log = session.log.clone();
    drop(session);
    // Read after the instance is destroyed, so teardown messages count.
    let validation_messages = log.lock().unwrap_or_else(|e| e.into_inner()).clone();
    let mut out = match rendered {
        Ok(r) => r,
        // A failed run's messages would otherwise be lost with the output.
        Err(e) if !validation_messages.is_empty() => {
            return Err(format!("{e}\nvalidation messages:\n{}", validation_messages.join("\n")).into())
        }
        Err(e) => return Err(e),
    };
    out.validation_messages = validation_messages;
    Ok(out)
}

// ---------------------------------------------------------------------------
// The command line.

#[allow(dead_code)]
const USAGE: &str = "\
engine_integration: a host engine recording dirocc's occlusion core into its own frames

Options:
  --scene PATH          glTF scene or generated:N (default: dirocc's default scene)
  --env PATH            lat-long EXR environment (default: assets/env/sky.exr)
  --width W --height H  image size (default 320x180)
  --frames F            frames to render (default 3)
  --resize-at K:WxH     switch to WxH before frame K
  --max-size WxH        dynamic resolution: every image made once at WxH, each frame in its corner
  --env-yaw DEGREES     turn the environment about +Y (OcclusionCore::set_environment_rotation)
  --specular R          ask the core for specular occlusion at GGX roughness R (FrameInputs::specular)
  --env-at K:PATH       switch the environment before frame K
  --discard-at K        record frame K once and drop it unsubmitted (OcclusionCore::discard), then again
  --reverse-z           draw the G-buffer with reversed depth (near 1, background 0)
  --depth-format F      d32 | d24s8 | d32s8 (default d32)
  --octahedral-normals  normals as their octahedral map in an RG32F target
  --export-visibility   ask the core for its visibility tiles (AO, bent normal, sector and light visibilities)
  --export-ao           ask the core for AO and the bent normal alone
  --host-lights         shade the extracted lights in this host (the core's output leaves them out)
  --output-format F     rgba32f | rgba16f | b10g11r11: the core's output image (default rgba32f)
  --no-position         no position target: the core reconstructs positions from depth
  --host-geometry       voxelize this host's own vertex/index buffers (else the core uploads the scene)
  --method M            none | ao | bent-normal | multi (default multi)
  --quantity Q          irradiance | radiance (default irradiance)
  --trace-factor N      1, 2 or 4 full-resolution pixels per traced pixel per axis (default 2)
  --voxels N            voxel grid resolution per axis (default 256)
  --validate            Khronos validation with synchronization validation
  --out PATH.png        tonemapped last frame (default out/engine_integration.png)
  --raw PATH            also the last frame's output as raw little-endian RGBA32F, rows top first
                        (numpy: np.fromfile(PATH, '<f4').reshape(H, W, 4))
  --help                this text";

#[allow(dead_code)]
fn parse_number(flag: &str, value: &str) -> Result<u32, String> {
    value.parse().map_err(|_| format!("{flag} {value:?}: expected a non-negative integer"))
}

#[allow(dead_code)]
fn parse_size(flag: &str, value: &str) -> Result<[u32; 2], String> {
    let (w, h) = value.split_once('x').ok_or_else(|| format!("{flag} {value:?}: expected WxH"))?;
    Ok([parse_number(flag, w)?, parse_number(flag, h)?])
}

/// `K:REST` of `--resize-at` and `--env-at`.
#[allow(dead_code)]
fn parse_at<'v>(flag: &str, value: &'v str) -> Result<(u32, &'v str), String> {
    let (k, rest) = value.split_once(':').ok_or_else(|| format!("{flag} {value:?}: expected K:..."))?;
    Ok((parse_number(flag, k)?, rest))
}

#[allow(dead_code)]
fn parse_method(value: &str) -> Result<Method, String> {
    [Method::None, Method::Ao, Method::BentNormal, Method::Multi]
        .into_iter()
        .find(|m| m.name() == value)
        .ok_or_else(|| format!("--method {value:?}: expected none, ao, bent-normal or multi"))
}

/// Where `main` writes the last frame.
#[allow(dead_code)]
struct Outputs {
    png: PathBuf,
    raw: Option<PathBuf>,
}

/// The options and the outputs; `None` after `--help`.
#[allow(dead_code)]
fn parse_args(mut args: impl Iterator<Item = String>) -> Result<Option<(HostOptions, Outputs)>, String> {
    let mut opts = HostOptions::default();
    let mut out = Outputs { png: PathBuf::from("out/engine_integration.png"), raw: None };
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--help" | "-h" => return Ok(None),
            "--scene" => opts.scene = Some(value()?.into()),
            "--env" => opts.env = Some(value()?.into()),
            "--width" => opts.size[0] = parse_number(&flag, &value()?)?,
            "--height" => opts.size[1] = parse_number(&flag, &value()?)?,
            "--frames" => opts.frames = parse_number(&flag, &value()?)?,
            "--resize-at" => {
                let v = value()?;
                let (k, size) = parse_at(&flag, &v)?;
                opts.resize_at = Some((k, parse_size(&flag, size)?));
            }
            "--env-at" => {
                let v = value()?;
                let (k, path) = parse_at(&flag, &v)?;
                opts.env_at = Some((k, path.into()));
            }
            "--env-yaw" => {
                let v = value()?;
                let degrees: f32 = v.parse().map_err(|_| format!("--env-yaw {v:?}: expected degrees"))?;
                opts.env_rotation = Mat3::from_rotation_y(degrees.to_radians());
            }
            "--specular" => {
                let v = value()?;
                opts.specular_roughness =
                    Some(v.parse().map_err(|_| format!("--specular {v:?}: expected a roughness"))?);
            }
            "--max-size" => opts.max_size = Some(parse_size(&flag, &value()?)?),
            "--discard-at" => opts.discard_at = Some(parse_number(&flag, &value()?)?),
            "--reverse-z" => opts.gbuffer.reverse_z = true,
            "--export-visibility" => opts.export_visibility = true,
            "--export-ao" => opts.export_ao_bent = true,
            "--output-format" => {
                opts.output_format = match value()?.as_str() {
                    "rgba32f" => OutputFormat::Rgba32f,
                    "rgba16f" => OutputFormat::Rgba16f,
                    "b10g11r11" => OutputFormat::B10g11r11,
                    other => return Err(format!("--output-format {other}: expected rgba32f, rgba16f or b10g11r11")),
                }
            }
            "--host-lights" => {
                opts.host_lights = true;
                // What this host shades them from.
                opts.export_visibility = true;
                opts.gbuffer.normal_format = vk::Format::R32G32B32A32_SFLOAT;
            }
            "--depth-format" => {
                opts.gbuffer.depth_format = match value()?.as_str() {
                    "d32" => vk::Format::D32_SFLOAT,
                    "d24s8" => vk::Format::D24_UNORM_S8_UINT,
                    "d32s8" => vk::Format::D32_SFLOAT_S8_UINT,
                    other => return Err(format!("--depth-format {other}: expected d32, d24s8 or d32s8")),
                }
            }
            "--octahedral-normals" => {
                opts.gbuffer.octahedral = true;
                opts.gbuffer.normal_format = vk::Format::R32G32_SFLOAT;
            }
            "--no-position" => opts.provide_position = false,
            "--host-geometry" => opts.host_geometry = true,
            "--validate" => opts.validate = true,
            "--method" => opts.method = parse_method(&value()?)?,
            "--quantity" => {
                opts.quantity = match value()?.as_str() {
                    "irradiance" => OutputQuantity::Irradiance,
                    "radiance" => OutputQuantity::Radiance,
                    other => return Err(format!("--quantity {other:?}: expected irradiance or radiance")),
                }
            }
            "--trace-factor" => opts.trace_factor = parse_number(&flag, &value()?)?,
            "--voxels" => opts.voxels = parse_number(&flag, &value()?)?,
            "--out" => out.png = value()?.into(),
            "--raw" => out.raw = Some(value()?.into()),
            other => return Err(format!("unknown option {other:?} (see --help)")),
        }
    }
    Ok(Some((opts, out)))
}

/// Reinhard per channel, then the sRGB transfer function, 8 bits.
#[allow(dead_code)]
fn tonemap(c: f32) -> u8 {
    let x = if c.is_finite() { c.max(0.0) } else { 0.0 };
    let x = x / (1.0 + x);
    let s = if x <= 0.003_130_8 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5).clamp(0.0, 255.0) as u8
}

#[allow(dead_code)]
fn write_png(path: &Path, size: [u32; 2], pixels: &[[f32; 4]]) -> Result<(), BoxError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let rgb: Vec<u8> = pixels.iter().flat_map(|p| [tonemap(p[0]), tonemap(p[1]), tonemap(p[2])]).collect();
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut encoder = png::Encoder::new(file, size[0], size[1]);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header()?.write_image_data(&rgb)?;
    Ok(())
}

/// The output as it came from the GPU, for comparing with `dirocc render --out X.exr`.
#[allow(dead_code)]
fn write_raw(path: &Path, size: [u32; 2], pixels: &[[f32; 4]]) -> Result<(), BoxError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    assert_eq!(pixels.len(), size[0] as usize * size[1] as usize);
    let bytes: Vec<u8> = pixels.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
    std::fs::write(path, bytes)?;
    Ok(())
}

#[allow(dead_code)]
fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// Per-pass GPU medians over the frames each pass ran in, in first-seen order.
#[allow(dead_code)]
fn print_timings(timings: &[FrameTiming]) {
    let mut names: Vec<&str> = Vec::new();
    for p in timings.iter().flat_map(|t| &t.passes) {
        if !names.contains(&p.name.as_str()) {
            names.push(&p.name);
        }
    }
    println!("{} frames timed; per-pass GPU medians:", timings.len());
    for name in names {
        let ms: Vec<f64> = timings.iter().filter_map(|t| t.pass_ms(name)).collect();
        println!("  {name:<28} {:>9.3} ms  ({} frames)", median(&ms), ms.len());
    }
    let totals: Vec<f64> = timings.iter().map(|t| t.gpu_total_ms).collect();
    println!("  {:<28} {:>9.3} ms", "frame total", median(&totals));
}

#[allow(dead_code)]
fn main() {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let (opts, out) = match parse_args(std::env::args().skip(1)) {
        Ok(Some(parsed)) => parsed,
        Ok(None) => {
            println!("{USAGE}");
            return;
        }
        Err(e) => {
            eprintln!("engine_integration: {e}");
            std::process::exit(1);
        }
    };
    let result = run_host(&opts).and_then(|mut output| {
        if opts.host_lights {
            output.pixels = add_host_lights(&output)?;
        }
        write_png(&out.png, output.size, &output.pixels)?;
        if let Some(path) = &out.raw {
            write_raw(path, output.size, &output.pixels)?;
        }
        Ok(output)
    });
    match result {
        Ok(output) => {
            print_timings(&output.timings);
            let finite = output.pixels.iter().all(|p| p.iter().all(|c| c.is_finite()));
            println!(
                "{}x{} written to {}; all pixels finite: {finite}",
                output.size[0],
                output.size[1],
                out.png.display()
            );
            println!("validation messages: {}", output.validation_messages.len());
            for m in &output.validation_messages {
                println!("  {m}");
            }
            if !finite || !output.validation_messages.is_empty() {
                std::process::exit(1);
            }
        }
        Err(e) => {
            eprintln!("engine_integration: {e}");
            std::process::exit(1);
        }
    }
}
