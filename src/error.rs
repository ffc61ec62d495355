//! One error type for the crate, with enough context to act on: which file,
//! which pass, which limit, which package to install.

use ash::vk;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(
        "no Vulkan driver could be loaded ({0}). On a headless Linux machine install Mesa's \
         software driver: `apt-get install mesa-vulkan-drivers` (lavapipe)"
    )]
    NoDriver(String),
    #[error(
        "no Vulkan physical device was found. On a headless Linux machine install \
         `mesa-vulkan-drivers` (lavapipe)"
    )]
    NoDevice,
    #[error("no Vulkan device matches --device {wanted:?}; available: {available}")]
    NoSuchDevice { wanted: String, available: String },
    #[error("device {device:?} lacks a required capability: {what}")]
    MissingFeature { device: String, what: String },
    #[error(
        "--validate needs the Khronos validation layer (VK_LAYER_KHRONOS_validation), which is \
         not installed: `apt-get install vulkan-validationlayers`"
    )]
    NoValidationLayer,
    #[error("{call} failed: {result}")]
    Vk { call: &'static str, result: vk::Result },
    #[error("GPU memory for {name:?}: {source}")]
    Alloc {
        name: String,
        #[source]
        source: gpu_allocator::AllocationError,
    },
    #[error("shader {0}")]
    Shader(String),
    #[error(transparent)]
    Env(#[from] crate::env::EnvError),
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    #[error("frame graph: {0}")]
    Graph(#[from] crate::graph::GraphError),
    #[error("{}: {msg}", path.display())]
    File { path: PathBuf, msg: String },
    #[error("{0}")]
    Invalid(String),
}

pub type Result<T> = std::result::Result<T, Error>;

/// Attaches the name of the failing Vulkan entry point to a `vk::Result`.
pub trait VkContext<T> {
    fn vk(self, call: &'static str) -> Result<T>;
}

impl<T> VkContext<T> for std::result::Result<T, vk::Result> {
    fn vk(self, call: &'static str) -> Result<T> {
        self.map_err(|result| Error::Vk { call, result })
    }
}

impl Error {
    pub fn file(path: impl Into<PathBuf>, msg: impl std::fmt::Display) -> Self {
        Error::File { path: path.into(), msg: msg.to_string() }
    }
}

/// Why an input `path` is refused before it is opened, if it exists but is
/// not a regular file (symbolic links followed): reading a FIFO blocks until
/// something writes to it, and a device need never end. `wanted` names what
/// a file there should be ("a glTF file"). `None` for a regular file, or for
/// a path whose metadata cannot be read (opening it reports why).
pub fn not_a_regular_file(path: &Path, wanted: &str) -> Option<String> {
    let kind = std::fs::metadata(path).ok()?.file_type();
    if kind.is_file() {
        return None;
    }
    if kind.is_dir() {
        return Some(format!("is a directory, not {wanted}"));
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let what = [
            (kind.is_fifo(), "a FIFO"),
            (kind.is_char_device(), "a character device"),
            (kind.is_block_device(), "a block device"),
            (kind.is_socket(), "a socket"),
        ];
        if let Some((_, what)) = what.iter().find(|(is, _)| *is) {
            return Some(format!("is not a regular file ({what})"));
        }
    }
    Some("is not a regular file".to_string())
}
