//! The CPU clock the profile's trace is laid out on (CLOCK_MONOTONIC) and
//! the GPU's timestamps related to it through VK_EXT_calibrated_timestamps,
//! which samples both clocks at one moment. std's `Instant` reads the same
//! clock on Linux but does not expose its value, so nothing could relate it
//! to the GPU's.

use super::context::Context;
use ash::vk;

/// Nanoseconds of CLOCK_MONOTONIC (Linux; the boot-relative clock the
/// Vulkan time domain `CLOCK_MONOTONIC_EXT` names). Declared here rather
/// than through the libc crate, which the lean library does not carry:
/// std links the C library, and on Linux `struct timespec` is two `long`s.
#[cfg(target_os = "linux")]
pub fn monotonic_ns() -> u64 {
    #[repr(C)]
    struct Timespec {
        tv_sec: std::ffi::c_long,
        tv_nsec: std::ffi::c_long,
    }
    extern "C" {
        fn clock_gettime(clock: std::ffi::c_int, ts: *mut Timespec) -> std::ffi::c_int;
    }
    /// <linux/time.h>
    const CLOCK_MONOTONIC: std::ffi::c_int = 1;
    let mut ts = Timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    let rc = unsafe { clock_gettime(CLOCK_MONOTONIC, &mut ts) };
    debug_assert_eq!(rc, 0);
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Elsewhere: nanoseconds since the first call (spans stay right relative
/// to one another; the calibration to the GPU's clock is not available).
#[cfg(not(target_os = "linux"))]
pub fn monotonic_ns() -> u64 {
    static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    START.get_or_init(std::time::Instant::now).elapsed().as_nanos() as u64
}

/// One moment on both clocks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibration {
    /// The device's timestamp counter (raw ticks, as queries return them).
    pub gpu_ticks: u64,
    /// CLOCK_MONOTONIC, ns.
    pub cpu_ns: u64,
    /// The driver's bound on how far apart the two samples may be, ns.
    pub max_deviation_ns: u64,
}

/// Whether the device can sample its timestamp counter together with
/// CLOCK_MONOTONIC (the extension and both time domains).
pub(super) fn supported(entry: &ash::Entry, instance: &ash::Instance, pd: vk::PhysicalDevice) -> bool {
    if !cfg!(target_os = "linux") {
        // `monotonic_ns` is not CLOCK_MONOTONIC there.
        return false;
    }
    // SAFETY: valid physical device of `instance`.
    let exts = unsafe { instance.enumerate_device_extension_properties(pd) }.unwrap_or_default();
    let name = ash::ext::calibrated_timestamps::NAME;
    if !exts.iter().any(|e| e.extension_name_as_c_str().map(|n| n == name).unwrap_or(false)) {
        return false;
    }
    let loader = ash::ext::calibrated_timestamps::Instance::new(entry, instance);
    // SAFETY: the device supports the extension (checked above), so the query is defined for it.
    let domains = unsafe { loader.get_physical_device_calibrateable_time_domains(pd) }.unwrap_or_default();
    domains.contains(&vk::TimeDomainEXT::DEVICE) && domains.contains(&vk::TimeDomainEXT::CLOCK_MONOTONIC)
}

impl Context {
    /// The device's timestamp counter and CLOCK_MONOTONIC sampled together;
    /// None when the extension is not enabled on this device (a host's
    /// device, or a driver without it) or the call fails.
    pub fn calibrate(&self) -> Option<Calibration> {
        let loader = self.calibrator.as_ref()?;
        let infos = [
            vk::CalibratedTimestampInfoEXT::default().time_domain(vk::TimeDomainEXT::DEVICE),
            vk::CalibratedTimestampInfoEXT::default().time_domain(vk::TimeDomainEXT::CLOCK_MONOTONIC),
        ];
        // SAFETY: the extension was enabled at device creation with both domains supported.
        let (stamps, max_deviation_ns) = unsafe { loader.get_calibrated_timestamps(&infos) }.ok()?;
        Some(Calibration { gpu_ticks: stamps[0], cpu_ns: stamps[1], max_deviation_ns })
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn monotonic_clock_moves_forward() {
        let a = super::monotonic_ns();
        std::thread::sleep(std::time::Duration::from_millis(2));
        let b = super::monotonic_ns();
        assert!(b >= a + 2_000_000, "{a} -> {b}");
    }
}
