//! Validation-layer messages routed through `log`, and counted: a test fails
//! on any warning or error the layers report, so the count is the contract.

use ash::vk;
use std::ffi::{c_void, CStr};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Shared between the messenger callback (which may run on driver threads)
/// and the code that asks how many messages were seen.
#[derive(Default)]
pub struct ValidationLog {
    count: AtomicUsize,
    /// The first messages in full, so a failing test can print them.
    first: Mutex<Vec<String>>,
}

impl ValidationLog {
    pub fn count(&self) -> usize {
        self.count.load(Ordering::SeqCst)
    }

    pub fn messages(&self) -> Vec<String> {
        self.first.lock().map(|m| m.clone()).unwrap_or_default()
    }

    fn record(&self, text: String) {
        self.count.fetch_add(1, Ordering::SeqCst);
        if let Ok(mut first) = self.first.lock() {
            if first.len() < 32 {
                first.push(text);
            }
        }
    }
}

pub fn messenger_info(log: &ValidationLog) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(
            vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                | vk::DebugUtilsMessageSeverityFlagsEXT::INFO,
        )
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(on_message))
        .user_data(log as *const ValidationLog as *mut c_void)
}

/// # Safety
/// Called by the Vulkan loader. `user_data` is the `ValidationLog` that the
/// `Context` keeps alive (boxed, never moved) for as long as the messenger exists.
unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    kind: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user_data: *mut c_void,
) -> vk::Bool32 {
    let text = if data.is_null() || (*data).p_message.is_null() {
        String::from("(no message)")
    } else {
        CStr::from_ptr((*data).p_message).to_string_lossy().into_owned()
    };
    let counted = severity
        .intersects(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING);
    if counted {
        if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
            log::error!("vulkan {kind:?}: {text}");
        } else {
            log::warn!("vulkan {kind:?}: {text}");
        }
        if !user_data.is_null() {
            (*(user_data as *const ValidationLog)).record(text);
        }
    } else {
        log::debug!("vulkan {kind:?}: {text}");
    }
    vk::FALSE
}
