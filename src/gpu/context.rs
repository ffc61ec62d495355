//! Instance, device, queue and allocator: the one place a Vulkan session is
//! opened and closed.

use super::debug::{messenger_info, ValidationLog};
use crate::error::{Error, Result, VkContext};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
#[cfg(feature = "window")]
use raw_window_handle::{RawDisplayHandle, RawWindowHandle};
use std::ffi::CStr;
use std::mem::ManuallyDrop;
use std::sync::{Arc, Mutex};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";
const CONSERVATIVE_RASTER: &CStr = c"VK_EXT_conservative_rasterization";

#[derive(Clone, Debug, Default)]
pub struct GpuOptions {
    /// `--device NAME|INDEX`: an index into the enumeration order, or a
    /// case-insensitive substring of the device name.
    pub device: Option<String>,
    /// Khronos validation + synchronization validation.
    pub validate: bool,
}

/// What later passes and the profile need to know about the chosen device.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    pub index: usize,
    pub name: String,
    pub device_type: String,
    pub driver_name: String,
    pub driver_info: String,
    pub api_version: String,
    pub driver_version: u32,
    pub timestamp_period_ns: f64,
    pub timestamp_valid_bits: u32,
    pub conservative_rasterization: bool,
    pub geometry_shader: bool,
    pub fragment_stores_and_atomics: bool,
    pub max_image_dimension_3d: u32,
    /// Fractional bits a LINEAR sampler resolves a texel coordinate to
    /// (Vulkan guarantees 4).
    pub sub_texel_precision_bits: u32,
    /// Fractional bits of the LOD a LINEAR mipmap blend uses (Vulkan
    /// guarantees 4).
    pub mipmap_precision_bits: u32,
    pub max_compute_workgroup_invocations: u32,
    /// Workgroup (shared) memory a compute shader may declare (bytes;
    /// Vulkan guarantees 16384).
    pub max_compute_shared_memory_size: u32,
    pub max_push_constants_size: u32,
    /// The largest range a storage buffer binding may cover (bytes).
    pub max_storage_buffer_range: u32,
    /// VK_EXT_conservative_rasterization's largest extra overestimation (pixels).
    pub max_extra_overestimation: f32,
    pub storage_image_extended_formats: bool,
    pub vendor_id: u32,
    /// VK_EXT_calibrated_timestamps enabled with the device and CLOCK_MONOTONIC
    /// domains (`Context::calibrate`); false on a host's device.
    pub calibrated_timestamps: bool,
}

pub struct Context {
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    pub physical: vk::PhysicalDevice,
    pub device: ash::Device,
    pub queue: vk::Queue,
    pub queue_family: u32,
    pub info: DeviceInfo,
    pub validation_enabled: bool,
    debug_instance: Option<ash::ext::debug_utils::Instance>,
    debug_device: Option<ash::ext::debug_utils::Device>,
    /// Present when `info.calibrated_timestamps` (src/gpu/clock.rs).
    pub(super) calibrator: Option<ash::ext::calibrated_timestamps::Device>,
    messenger: vk::DebugUtilsMessengerEXT,
    // Boxed so the messenger's user-data pointer stays valid; dropped last.
    validation: Box<ValidationLog>,
    /// Shared with the host when it brought its own (`HostDevice::allocator`).
    pub(super) allocator: ManuallyDrop<Arc<Mutex<Allocator>>>,
    /// False when the instance and device are a host's: they are not destroyed here.
    owns_device: bool,
    pub(super) command_pool: vk::CommandPool,
    pub(super) samplers: [vk::Sampler; 4],
}

pub type Gpu = Arc<Context>;

/// A host engine's Vulkan objects, for running dirocc on them
/// (`Context::from_host`). The host keeps ownership: dirocc never destroys
/// the instance or device. See docs/integration.md for what the device
/// must have enabled.
pub struct HostDevice {
    /// The host's Vulkan loader.
    pub entry: ash::Entry,
    /// The host's instance (Vulkan 1.3).
    pub instance: ash::Instance,
    /// The physical device `device` was made on.
    pub physical: vk::PhysicalDevice,
    /// The host's device, with the features docs/integration.md lists.
    pub device: ash::Device,
    /// The family of the queues the host records the core on: graphics,
    /// compute and timestamps.
    pub queue_family: u32,
    /// Used only for one-off uploads while setting up (and on an
    /// environment change), each waited on its own fence; never per frame.
    pub queue: vk::Queue,
    /// The host's allocator, shared; `None`: dirocc makes its own.
    pub allocator: Option<Arc<Mutex<Allocator>>>,
    /// Whether the host enabled VK_EXT_conservative_rasterization on `device`.
    pub conservative_rasterization: bool,
}

fn api_string(v: u32) -> String {
    format!("{}.{}.{}", vk::api_version_major(v), vk::api_version_minor(v), vk::api_version_patch(v))
}

/// Devices visible to the loader, as `(index, name, type)`, for `dirocc info`
/// and for the error when `--device` matches nothing.
pub fn list_devices(instance: &ash::Instance) -> Result<Vec<(vk::PhysicalDevice, String, vk::PhysicalDeviceType)>> {
    // SAFETY: the instance is valid for the duration of the call.
    let devices = unsafe { instance.enumerate_physical_devices() }.vk("vkEnumeratePhysicalDevices")?;
    Ok(devices
        .into_iter()
        .map(|pd| {
            // SAFETY: `pd` was just enumerated from this instance.
            let p = unsafe { instance.get_physical_device_properties(pd) };
            let name = p.device_name_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            (pd, name, p.device_type)
        })
        .collect())
}

fn choose_device(instance: &ash::Instance, wanted: Option<&str>) -> Result<(usize, vk::PhysicalDevice)> {
    let devices = list_devices(instance)?;
    if devices.is_empty() {
        return Err(Error::NoDevice);
    }
    let found = match wanted {
        Some(w) => match w.parse::<usize>() {
            Ok(i) => devices.get(i).map(|d| (i, d.0)),
            Err(_) => {
                let lw = w.to_lowercase();
                devices.iter().enumerate().find(|(_, d)| d.1.to_lowercase().contains(&lw)).map(|(i, d)| (i, d.0))
            }
        },
        None => devices
            .iter()
            .enumerate()
            .find(|(_, d)| d.2 == vk::PhysicalDeviceType::DISCRETE_GPU)
            .or_else(|| devices.iter().enumerate().next())
            .map(|(i, d)| (i, d.0)),
    };
    found.ok_or_else(|| Error::NoSuchDevice {
        wanted: wanted.unwrap_or_default().to_string(),
        available: devices.iter().enumerate().map(|(i, d)| format!("{i}: {}", d.1)).collect::<Vec<_>>().join(", "),
    })
}

/// The window a context presents to (`dirocc view`): its display and window
/// handles, from which the instance's surface extensions and the surface
/// itself are made.
#[cfg(feature = "window")]
#[derive(Clone, Copy, Debug)]
pub struct WindowHandles {
    pub display: RawDisplayHandle,
    pub window: RawWindowHandle,
}

/// Without the feature `window` there are no window handles to give: the
/// context is offscreen only.
#[cfg(not(feature = "window"))]
#[derive(Clone, Copy, Debug)]
pub enum WindowHandles {}

/// The instance extensions the window's surface needs.
#[cfg(feature = "window")]
fn surface_extensions(w: &WindowHandles) -> Result<&'static [*const std::ffi::c_char]> {
    ash_window::enumerate_required_extensions(w.display).vk("enumerate_required_extensions")
}

#[cfg(not(feature = "window"))]
fn surface_extensions(w: &WindowHandles) -> Result<&'static [*const std::ffi::c_char]> {
    match *w {}
}

/// The window's surface, on an instance made with `surface_extensions`.
#[cfg(feature = "window")]
fn create_surface(entry: &ash::Entry, instance: &ash::Instance, w: &WindowHandles) -> Result<vk::SurfaceKHR> {
    // SAFETY: the handles are of a live window (the caller keeps it open
    // while the surface lives); the instance has its extensions.
    unsafe { ash_window::create_surface(entry, instance, w.display, w.window, None) }.vk("vkCreateSurfaceKHR")
}

#[cfg(not(feature = "window"))]
fn create_surface(_: &ash::Entry, _: &ash::Instance, w: &WindowHandles) -> Result<vk::SurfaceKHR> {
    match *w {}
}

/// The instance extensions to enable, and whether VK_EXT_debug_utils is
/// among them: debug utils where the loader has it, validation's own
/// extension with `--validate`, the window system's surface extensions
/// with a window. A validation request the loader cannot meet is refused
/// here, before any instance exists.
fn instance_extensions(
    entry: &ash::Entry,
    options: &GpuOptions,
    window: Option<&WindowHandles>,
) -> Result<(Vec<*const std::ffi::c_char>, bool)> {
    // SAFETY: plain queries on a loaded entry.
    let layers = unsafe { entry.enumerate_instance_layer_properties() }.vk("vkEnumerateInstanceLayerProperties")?;
    let has_layer = layers.iter().any(|l| l.layer_name_as_c_str().map(|n| n == VALIDATION_LAYER).unwrap_or(false));
    if options.validate && !has_layer {
        return Err(Error::NoValidationLayer);
    }
    let exts =
        unsafe { entry.enumerate_instance_extension_properties(None) }.vk("vkEnumerateInstanceExtensionProperties")?;
    let has_debug_utils =
        exts.iter().any(|e| e.extension_name_as_c_str().map(|n| n == ash::ext::debug_utils::NAME).unwrap_or(false));
    if options.validate && !has_debug_utils {
        return Err(Error::MissingFeature {
            device: "instance".into(),
            what: "VK_EXT_debug_utils (needed to receive validation messages)".into(),
        });
    }
    let mut ext_names = if has_debug_utils { vec![ash::ext::debug_utils::NAME.as_ptr()] } else { vec![] };
    if options.validate {
        // Newer layers want the extension named when its struct is chained.
        // SAFETY: plain query on a loaded entry.
        let layer_exts = unsafe { entry.enumerate_instance_extension_properties(Some(VALIDATION_LAYER)) }
            .vk("vkEnumerateInstanceExtensionProperties")?;
        let name = ash::ext::validation_features::NAME;
        if layer_exts.iter().any(|e| e.extension_name_as_c_str().map(|n| n == name).unwrap_or(false)) {
            ext_names.push(name.as_ptr());
        }
    }
    // Opt-in: the surface extensions of the window system (VK_KHR_surface
    // and e.g. VK_KHR_xlib_surface), each checked against the loader's list.
    if let Some(w) = window {
        let wanted = surface_extensions(w)?;
        for &name in wanted {
            // SAFETY: ash-window returns pointers to its static NUL-terminated names.
            let cname = unsafe { CStr::from_ptr(name) };
            if !exts.iter().any(|e| e.extension_name_as_c_str().map(|n| n == cname).unwrap_or(false)) {
                return Err(Error::MissingFeature {
                    device: "instance".into(),
                    what: format!("{} (to show a window)", cname.to_string_lossy()),
                });
            }
            ext_names.push(name);
        }
    }
    Ok((ext_names, has_debug_utils))
}

/// The instance with `ext_names`; with `--validate`, the Khronos layer with
/// synchronization validation and a messenger that also sees instance
/// creation itself. A loader without a usable driver is `NoDriver`.
fn create_instance(
    entry: &ash::Entry,
    options: &GpuOptions,
    validation: &ValidationLog,
    ext_names: &[*const std::ffi::c_char],
) -> Result<ash::Instance> {
    let app = vk::ApplicationInfo::default()
        .application_name(c"dirocc")
        .engine_name(c"dirocc")
        .api_version(vk::API_VERSION_1_3);
    let layer_names = if options.validate { vec![VALIDATION_LAYER.as_ptr()] } else { vec![] };
    let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
    let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
    let mut instance_messenger = messenger_info(validation);
    let mut create = vk::InstanceCreateInfo::default()
        .application_info(&app)
        .enabled_layer_names(&layer_names)
        .enabled_extension_names(ext_names);
    if options.validate {
        create = create.push_next(&mut features).push_next(&mut instance_messenger);
    }
    // SAFETY: every pointer in `create` refers to locals that outlive the call.
    unsafe { entry.create_instance(&create, None) }.map_err(|e| match e {
        vk::Result::ERROR_INCOMPATIBLE_DRIVER | vk::Result::ERROR_INITIALIZATION_FAILED => {
            Error::NoDriver(format!("vkCreateInstance: {e}"))
        }
        other => Error::Vk { call: "vkCreateInstance", result: other },
    })
}

/// The debug-utils functions where the instance has them, and with
/// `--validate` the messenger that feeds `validation` (else a null one).
fn debug_messenger(
    entry: &ash::Entry,
    instance: &ash::Instance,
    options: &GpuOptions,
    validation: &ValidationLog,
    has_debug_utils: bool,
) -> Result<(Option<ash::ext::debug_utils::Instance>, vk::DebugUtilsMessengerEXT)> {
    if !has_debug_utils {
        return Ok((None, vk::DebugUtilsMessengerEXT::null()));
    }
    let di = ash::ext::debug_utils::Instance::new(entry, instance);
    let m = if options.validate {
        // SAFETY: `validation` is boxed and outlives the messenger (destroyed in Drop first).
        unsafe { di.create_debug_utils_messenger(&messenger_info(validation), None) }
            .vk("vkCreateDebugUtilsMessengerEXT")?
    } else {
        vk::DebugUtilsMessengerEXT::null()
    };
    Ok((Some(di), m))
}

/// `find_queue_family` with the window's surface, if any, as the test of
/// which families can present.
fn presenting_queue_family(
    entry: &ash::Entry,
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    info: &DeviceInfo,
    surface: Option<vk::SurfaceKHR>,
) -> Result<u32> {
    let surface_fn = surface.map(|s| (ash::khr::surface::Instance::new(entry, instance), s));
    let can_present = |family: u32| match &surface_fn {
        // SAFETY: valid physical device, family index in range, surface of this instance.
        Some((f, s)) => unsafe { f.get_physical_device_surface_support(physical, family, *s) }.unwrap_or(false),
        None => true,
    };
    find_queue_family(instance, physical, info, &can_present)
}

impl Context {
    /// An offscreen context: no surface extensions, no swapchain (the CLI
    /// commands, the tests, CI).
    pub fn new(options: &GpuOptions) -> Result<Gpu> {
        Self::open(options, None).map(|(gpu, _)| gpu)
    }

    /// A context that presents to `window`: the instance gets the window
    /// system's surface extensions, the device VK_KHR_swapchain, and the
    /// queue family chosen is one that can present to the window's surface.
    /// Returns the surface with it; its owner (`gpu::Swapchain`) destroys it.
    pub fn for_window(options: &GpuOptions, window: WindowHandles) -> Result<(Gpu, vk::SurfaceKHR)> {
        let (gpu, surface) = Self::open(options, Some(window))?;
        let surface = surface.ok_or_else(|| Error::Invalid("no surface was made for the window".into()))?;
        Ok((gpu, surface))
    }

    /// The session's objects in the order they depend on each other: the
    /// instance and its messenger, the window's surface, the device and its
    /// queue, then dirocc's own allocator, pool and samplers on it.
    fn open(options: &GpuOptions, window: Option<WindowHandles>) -> Result<(Gpu, Option<vk::SurfaceKHR>)> {
        // SAFETY: loading the system loader library; failure is reported, not assumed.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| Error::NoDriver(e.to_string()))?;
        let validation = Box::new(ValidationLog::default());
        let (ext_names, has_debug_utils) = instance_extensions(&entry, options, window.as_ref())?;
        let instance = create_instance(&entry, options, &validation, &ext_names)?;
        let (debug_instance, messenger) = debug_messenger(&entry, &instance, options, &validation, has_debug_utils)?;

        let surface = match &window {
            Some(w) => Some(create_surface(&entry, &instance, w)?),
            None => None,
        };
        let (index, physical) = choose_device(&instance, options.device.as_deref())?;
        let mut info = query_info(&instance, physical, index)?;
        let queue_family = presenting_queue_family(&entry, &instance, physical, &info, surface)?;
        // SAFETY: valid physical device.
        info.timestamp_valid_bits = unsafe { instance.get_physical_device_queue_family_properties(physical) }
            [queue_family as usize]
            .timestamp_valid_bits;
        info.calibrated_timestamps = super::clock::supported(&entry, &instance, physical);

        let device = create_device(&instance, physical, queue_family, &info, surface.is_some())?;
        let calibrator =
            info.calibrated_timestamps.then(|| ash::ext::calibrated_timestamps::Device::new(&instance, &device));
        // SAFETY: family and index 0 exist, they were requested at device creation.
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        let debug_device = has_debug_utils.then(|| ash::ext::debug_utils::Device::new(&instance, &device));

        let allocator = new_allocator(&instance, &device, physical)?;
        let command_pool = one_shot_pool(&device, queue_family)?;
        if let Some(d) = &debug_device {
            let info = vk::DebugUtilsObjectNameInfoEXT::default()
                .object_handle(command_pool)
                .object_name(c"one-shot commands");
            // SAFETY: the pool was just created on this device.
            let _ = unsafe { d.set_debug_utils_object_name(&info) };
        }
        let samplers = super::resources::create_samplers(&device)?;

        let ctx = Context {
            entry,
            instance,
            physical,
            device,
            queue,
            queue_family,
            info,
            validation_enabled: options.validate,
            debug_instance,
            debug_device,
            calibrator,
            messenger,
            validation,
            allocator: ManuallyDrop::new(Arc::new(Mutex::new(allocator))),
            owns_device: true,
            command_pool,
            samplers,
        };
        for (i, s) in ctx.samplers.iter().enumerate() {
            ctx.name(*s, &format!("sampler{i}"));
        }
        log::info!(
            "device {}: {} ({} {}), Vulkan {}",
            ctx.info.index,
            ctx.info.name,
            ctx.info.driver_name,
            ctx.info.driver_info,
            ctx.info.api_version
        );
        Ok((Arc::new(ctx), surface))
    }

    /// A context on a host's instance and device (the occlusion core as a
    /// library). Validation is the host's: its messenger sees dirocc's calls.
    pub fn from_host(host: HostDevice) -> Result<Gpu> {
        let HostDevice {
            entry,
            instance,
            physical,
            device,
            queue_family,
            queue,
            allocator,
            conservative_rasterization,
        } = host;
        // SAFETY: the host vouches that `physical` belongs to `instance`.
        let devices = unsafe { instance.enumerate_physical_devices() }.vk("vkEnumeratePhysicalDevices")?;
        let index = devices.iter().position(|d| *d == physical).ok_or_else(|| {
            Error::Invalid("HostDevice::physical is not a physical device of HostDevice::instance".into())
        })?;
        let mut info = query_info(&instance, physical, index)?;
        // SAFETY: valid physical device.
        let families = unsafe { instance.get_physical_device_queue_family_properties(physical) };
        let family = families.get(queue_family as usize).ok_or_else(|| {
            Error::Invalid(format!("HostDevice::queue_family {queue_family}: the device has {}", families.len()))
        })?;
        let wanted = vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE;
        if !family.queue_flags.contains(wanted) || family.timestamp_valid_bits == 0 {
            return Err(Error::MissingFeature {
                device: info.name.clone(),
                what: format!("queue family {queue_family} with graphics, compute and timestamps"),
            });
        }
        info.timestamp_valid_bits = family.timestamp_valid_bits;
        info.conservative_rasterization &= conservative_rasterization;
        let allocator = match allocator {
            Some(a) => a,
            None => Arc::new(Mutex::new(new_allocator(&instance, &device, physical)?)),
        };
        let command_pool = one_shot_pool(&device, queue_family)?;
        let samplers = super::resources::create_samplers(&device)?;
        Ok(Arc::new(Context {
            entry,
            instance,
            physical,
            device,
            queue,
            queue_family,
            info,
            validation_enabled: false,
            debug_instance: None,
            debug_device: None,
            calibrator: None,
            messenger: vk::DebugUtilsMessengerEXT::null(),
            validation: Box::default(),
            allocator: ManuallyDrop::new(allocator),
            owns_device: false,
            command_pool,
            samplers,
        }))
    }

    /// Number of validation warnings and errors seen so far.
    pub fn validation_messages(&self) -> usize {
        self.validation.count()
    }

    pub fn validation_log(&self) -> Vec<String> {
        self.validation.messages()
    }

    /// Gives a Vulkan object a name that validation messages and captures show.
    pub fn name<H: vk::Handle>(&self, handle: H, name: &str) {
        if let Some(d) = &self.debug_device {
            let Ok(cname) = std::ffi::CString::new(name) else { return };
            let info = vk::DebugUtilsObjectNameInfoEXT::default().object_handle(handle).object_name(&cname);
            // SAFETY: handle belongs to this device; naming cannot invalidate it.
            let _ = unsafe { d.set_debug_utils_object_name(&info) };
        }
    }

    pub fn begin_label(&self, cmd: vk::CommandBuffer, name: &str) {
        if let Some(d) = &self.debug_device {
            let Ok(cname) = std::ffi::CString::new(name) else { return };
            let label = vk::DebugUtilsLabelEXT::default().label_name(&cname);
            // SAFETY: `cmd` is in the recording state (callers only label while recording).
            unsafe { d.cmd_begin_debug_utils_label(cmd, &label) };
        }
    }

    pub fn end_label(&self, cmd: vk::CommandBuffer) {
        if let Some(d) = &self.debug_device {
            // SAFETY: paired with `begin_label` on the same recording command buffer.
            unsafe { d.cmd_end_debug_utils_label(cmd) };
        }
    }

    /// Whether optimally tiled images of `format` support all of `features`.
    pub fn format_supports(&self, format: vk::Format, features: vk::FormatFeatureFlags) -> bool {
        // SAFETY: valid instance and physical device.
        let p = unsafe { self.instance.get_physical_device_format_properties(self.physical, format) };
        p.optimal_tiling_features.contains(features)
    }

    pub fn wait_idle(&self) -> Result<()> {
        // SAFETY: valid device.
        unsafe { self.device.device_wait_idle() }.vk("vkDeviceWaitIdle")
    }
}

fn new_allocator(instance: &ash::Instance, device: &ash::Device, physical: vk::PhysicalDevice) -> Result<Allocator> {
    Allocator::new(&AllocatorCreateDesc {
        instance: instance.clone(),
        device: device.clone(),
        physical_device: physical,
        debug_settings: Default::default(),
        buffer_device_address: false,
        allocation_sizes: Default::default(),
    })
    .map_err(|source| Error::Alloc { name: "allocator".into(), source })
}

/// The pool of `Context::one_shot` (uploads), dirocc's own on any device.
fn one_shot_pool(device: &ash::Device, queue_family: u32) -> Result<vk::CommandPool> {
    let pool_info = vk::CommandPoolCreateInfo::default()
        .queue_family_index(queue_family)
        .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
    // SAFETY: valid device and create info.
    unsafe { device.create_command_pool(&pool_info, None) }.vk("vkCreateCommandPool")
}

fn query_info(instance: &ash::Instance, pd: vk::PhysicalDevice, index: usize) -> Result<DeviceInfo> {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
    // SAFETY: valid physical device; the chained struct outlives the call.
    unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
    let p = props2.properties;
    let features = unsafe { instance.get_physical_device_features(pd) };
    let exts =
        unsafe { instance.enumerate_device_extension_properties(pd) }.vk("vkEnumerateDeviceExtensionProperties")?;
    let has = |n: &CStr| exts.iter().any(|e| e.extension_name_as_c_str().map(|x| x == n).unwrap_or(false));
    let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    let ts_bits = families
        .iter()
        .filter(|f| f.queue_flags.contains(vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE))
        .map(|f| f.timestamp_valid_bits)
        .max()
        .unwrap_or(0);
    let cstr =
        |s: std::result::Result<&CStr, ()>| s.map(|c: &CStr| c.to_string_lossy().into_owned()).unwrap_or_default();
    Ok(DeviceInfo {
        index,
        name: cstr(p.device_name_as_c_str().map_err(|_| ())),
        device_type: format!("{:?}", p.device_type),
        driver_name: cstr(driver.driver_name_as_c_str().map_err(|_| ())),
        driver_info: cstr(driver.driver_info_as_c_str().map_err(|_| ())),
        api_version: api_string(p.api_version),
        driver_version: p.driver_version,
        timestamp_period_ns: p.limits.timestamp_period as f64,
        timestamp_valid_bits: ts_bits,
        conservative_rasterization: has(CONSERVATIVE_RASTER),
        geometry_shader: features.geometry_shader == vk::TRUE,
        fragment_stores_and_atomics: features.fragment_stores_and_atomics == vk::TRUE,
        max_image_dimension_3d: p.limits.max_image_dimension3_d,
        sub_texel_precision_bits: p.limits.sub_texel_precision_bits,
        mipmap_precision_bits: p.limits.mipmap_precision_bits,
        max_compute_workgroup_invocations: p.limits.max_compute_work_group_invocations,
        max_compute_shared_memory_size: p.limits.max_compute_shared_memory_size,
        max_push_constants_size: p.limits.max_push_constants_size,
        max_storage_buffer_range: p.limits.max_storage_buffer_range,
        max_extra_overestimation: if has(CONSERVATIVE_RASTER) {
            let mut cr = vk::PhysicalDeviceConservativeRasterizationPropertiesEXT::default();
            let mut p2 = vk::PhysicalDeviceProperties2::default().push_next(&mut cr);
            // SAFETY: the extension is supported, so its struct may be chained.
            unsafe { instance.get_physical_device_properties2(pd, &mut p2) };
            cr.max_extra_primitive_overestimation_size
        } else {
            0.0
        },
        storage_image_extended_formats: features.shader_storage_image_extended_formats == vk::TRUE,
        vendor_id: p.vendor_id,
        // Set by `Context::new` once the device is known to enable it.
        calibrated_timestamps: false,
    })
}

/// The first family with graphics, compute and timestamps; with a window,
/// the first of those that can also present to its surface (`can_present`
/// is always true offscreen), since frames are submitted and presented on
/// one queue.
fn find_queue_family(
    instance: &ash::Instance,
    pd: vk::PhysicalDevice,
    info: &DeviceInfo,
    can_present: &dyn Fn(u32) -> bool,
) -> Result<u32> {
    // SAFETY: valid physical device.
    let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    let wanted = vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE;
    let usable: Vec<u32> = (0..families.len() as u32)
        .filter(|&i| families[i as usize].queue_flags.contains(wanted) && families[i as usize].timestamp_valid_bits > 0)
        .collect();
    let Some(&first) = usable.first() else {
        return Err(Error::MissingFeature {
            device: info.name.clone(),
            what: "a graphics+compute queue with timestamp support (timestampValidBits > 0)".into(),
        });
    };
    match usable.iter().copied().find(|&i| can_present(i)) {
        Some(i) => Ok(i),
        None => Err(Error::MissingFeature {
            device: info.name.clone(),
            what: format!(
                "a graphics+compute queue family that can present to the window (family {first} cannot; \
                 try another --device)"
            ),
        }),
    }
}

fn create_device(
    instance: &ash::Instance,
    pd: vk::PhysicalDevice,
    family: u32,
    info: &DeviceInfo,
    swapchain: bool,
) -> Result<ash::Device> {
    let mut f13 = vk::PhysicalDeviceVulkan13Features::default();
    let mut f12 = vk::PhysicalDeviceVulkan12Features::default();
    let mut f2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut f13).push_next(&mut f12);
    // SAFETY: valid physical device; chained structs outlive the call.
    unsafe { instance.get_physical_device_features2(pd, &mut f2) };
    let base = f2.features;
    let missing = |what: &str| Error::MissingFeature { device: info.name.clone(), what: what.into() };
    if vk::api_version_minor(vk_version(&info.api_version)) < 3 {
        return Err(missing("Vulkan 1.3"));
    }
    if f13.synchronization2 == vk::FALSE {
        return Err(missing("synchronization2"));
    }
    if f13.dynamic_rendering == vk::FALSE {
        return Err(missing("dynamicRendering"));
    }
    // maintenance4 is required of every 1.3 device; SPIR-V 1.6 (LocalSizeId) needs it on.
    let mut enable13 =
        vk::PhysicalDeviceVulkan13Features::default().synchronization2(true).dynamic_rendering(true).maintenance4(true);
    let enable = vk::PhysicalDeviceFeatures::default()
        .geometry_shader(base.geometry_shader == vk::TRUE)
        .fragment_stores_and_atomics(base.fragment_stores_and_atomics == vk::TRUE)
        .shader_storage_image_write_without_format(base.shader_storage_image_write_without_format == vk::TRUE)
        .shader_storage_image_extended_formats(base.shader_storage_image_extended_formats == vk::TRUE);
    let mut enable2 = vk::PhysicalDeviceFeatures2::default().features(enable).push_next(&mut enable13);
    let mut ext_names = vec![];
    if info.conservative_rasterization {
        ext_names.push(CONSERVATIVE_RASTER.as_ptr());
    }
    if info.calibrated_timestamps {
        ext_names.push(ash::ext::calibrated_timestamps::NAME.as_ptr());
    }
    if swapchain {
        // A window's context only; every device that presents has it, and
        // one that lacks it fails here with the extension named.
        ext_names.push(ash::khr::swapchain::NAME.as_ptr());
    }
    let priorities = [1.0f32];
    let queues = [vk::DeviceQueueCreateInfo::default().queue_family_index(family).queue_priorities(&priorities)];
    let create = vk::DeviceCreateInfo::default()
        .queue_create_infos(&queues)
        .enabled_extension_names(&ext_names)
        .push_next(&mut enable2);
    // SAFETY: all pointers refer to locals that outlive the call; features were queried as supported.
    unsafe { instance.create_device(pd, &create, None) }.vk("vkCreateDevice")
}

fn vk_version(s: &str) -> u32 {
    let mut it = s.split('.').map(|p| p.parse::<u32>().unwrap_or(0));
    vk::make_api_version(0, it.next().unwrap_or(0), it.next().unwrap_or(0), it.next().unwrap_or(0))
}

impl Drop for Context {
    fn drop(&mut self) {
        // SAFETY: every resource holding an `Arc<Context>` is gone (we are its last
        // owner), so nothing refers to the pool, samplers or allocator any more.
        unsafe {
            if self.owns_device {
                let _ = self.device.device_wait_idle();
            }
            for s in self.samplers {
                self.device.destroy_sampler(s, None);
            }
            self.device.destroy_command_pool(self.command_pool, None);
            // A shared allocator lives on in the host.
            ManuallyDrop::drop(&mut self.allocator);
            if !self.owns_device {
                // The host destroys its device and instance.
                return;
            }
            self.device.destroy_device(None);
            if let Some(di) = &self.debug_instance {
                if self.messenger != vk::DebugUtilsMessengerEXT::null() {
                    di.destroy_debug_utils_messenger(self.messenger, None);
                }
            }
            self.instance.destroy_instance(None);
        }
    }
}
