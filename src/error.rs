//! One error type for the crate, with enough context to act on: which file,
//! which pass, which limit, which package to install; and the errors of
//! the environment, the scene and the frame graph it wraps, defined here
//! (and re-exported by their modules) so that this module imports none of
//! them.

use ash::vk;
use glam::Vec3;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Every error of the crate. Each variant's message (its `#[error]`) says
/// what went wrong and what to do; variants and fields are named after it.
#[allow(missing_docs)]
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
    Env(#[from] EnvError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error("frame graph: {0}")]
    Graph(#[from] GraphError),
    #[error("{}: {msg}", path.display())]
    File { path: PathBuf, msg: String },
    #[error("{0}")]
    Invalid(String),
}

/// An environment map that cannot be used (the message names the file).
#[allow(missing_docs)]
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    #[error("env {}: cannot read file: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("env {}: not a readable OpenEXR image: {reason}", path.display())]
    Decode { path: PathBuf, reason: String },
    #[error("env {}: no layer has R, G and B channels (channels found: {found})", path.display())]
    MissingChannels { path: PathBuf, found: String },
    #[error("env {name}: {width}×{height} image; a map needs at least one texel")]
    ZeroSize { name: String, width: usize, height: usize },
    #[error("env {name}: {width}x{height} exceeds the limit of {limit} texels (no device binds the row tables of a larger map; downsample it)")]
    TooLarge { name: String, width: usize, height: usize, limit: usize },
    #[error(
        "env {name}: {width}×{height} is far from 2:1: a lat-long map is 2:1 (width = 2 × height; maps from 1:2 to 8:1 \
         are used stretched), and the sector prefilter's work grows with the rows; resample it to 2:1, e.g. {}×{} \
         for as many texels",
        suggested[0],
        suggested[1]
    )]
    FarFromTwoToOne { name: String, width: usize, height: usize, suggested: [usize; 2] },
    #[error("env {name}: {width}x{height} needs {expected} texels, got {got}")]
    SizeMismatch { name: String, width: u32, height: u32, expected: usize, got: usize },
    #[error("env {}: cannot write OpenEXR: {reason}", path.display())]
    Write { path: PathBuf, reason: String },
    #[error("env {}: {what}", path.display())]
    NotAFile { path: PathBuf, what: String },
    #[error(
        "env {name}: texel ({x}, {y}) has radiance {value:e}, beyond ±{limit:e} (sums over the map would overflow f32)"
    )]
    TooBright { name: String, x: usize, y: usize, value: f32, limit: f32 },
    #[error("env {name}: no texel has positive radiance ({negative} with negative channels, {non_finite} with NaN or infinite ones, the rest black): nothing would light the scene")]
    Unlit { name: String, negative: usize, non_finite: usize },
    #[error("env {}: channels {channels} hold unsigned integers; environment maps are radiance, stored as half or float", path.display())]
    IntegerChannels { path: PathBuf, channels: String },
}

/// A scene that cannot be used (the message names the file and the node).
#[allow(missing_docs)]
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("scene {}: cannot read file: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("scene {}: not a valid glTF file: {reason}", path.display())]
    Parse { path: PathBuf, reason: String },
    #[error("scene {}: requires glTF extension {extension}, which this loader does not support", path.display())]
    UnsupportedExtension { path: PathBuf, extension: String },
    #[error("scene {}: cannot load buffers: {reason}", path.display())]
    Buffers { path: PathBuf, reason: String },
    #[error("scene {}: {what} URI {uri:?}: {reason}", path.display())]
    BadUri { path: PathBuf, what: String, uri: String, reason: String },
    #[error("scene {}: buffer {index}: the file {} {what} (URI {uri:?})", path.display(), file.display())]
    MissingBuffer { path: PathBuf, index: usize, uri: String, file: PathBuf, what: String },
    #[error("scene {}: no triangles: {reason}", path.display())]
    NoTriangles { path: PathBuf, reason: String },
    #[error("scene {}: the {triangles} triangle(s) all lie in one point (zero-size bounds at {at}); nothing to render", path.display())]
    Degenerate { path: PathBuf, triangles: usize, at: Vec3 },
    #[error("scene {}: {reason}; the smallest node is {node:?} (scale {scale:e}, at {at})", path.display())]
    Unresolvable { path: PathBuf, reason: String, node: String, scale: f32, at: Vec3 },
    #[error("scene {}: none of its {triangles} triangle(s) has an area (each is a line or a point); nothing to render", path.display())]
    NoArea { path: PathBuf, triangles: usize },
    #[error("scene {}: the file contains no scene", path.display())]
    NoScene { path: PathBuf },
    #[error("scene {}: animation {reason}", path.display())]
    BadAnimation { path: PathBuf, reason: String },
    #[error("scene {}: node {node}: {reason}", path.display())]
    BadNode { path: PathBuf, node: usize, reason: String },
    #[error("scene {}: mesh {mesh} primitive {primitive}: {reason}", path.display())]
    BadPrimitive { path: PathBuf, mesh: usize, primitive: usize, reason: String },
    #[error("scene {}: {what}", path.display())]
    NotAFile { path: PathBuf, what: String },
    #[error("scene {spec}: {reason}")]
    Generated { spec: String, reason: String },
}

/// A frame graph that cannot be compiled (the message names the pass).
#[allow(missing_docs)]
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GraphError {
    #[error("pass {pass:?} reads {resource:?} mip {mip}, which no earlier pass writes and which was not imported with contents")]
    ReadBeforeWrite { pass: String, resource: String, mip: u32 },
    #[error("pass {pass:?} step {step}: {resource:?} mip {mip} is used as {first} and {second} at once")]
    Conflict { pass: String, step: usize, resource: String, mip: u32, first: String, second: String },
    #[error("pass {pass:?}: mips {range:?} of {resource:?} are outside its {levels} level(s)")]
    OutOfRange { pass: String, resource: String, range: Range<u32>, levels: u32 },
    #[error("pass {pass:?} uses resource #{id}, which was never declared")]
    UnknownResource { pass: String, id: usize },
    #[error("two passes are named {0:?}; names identify passes in profiles")]
    DuplicatePass(String),
    #[error("two resources are named {0:?}; names key transients and carried states")]
    DuplicateResource(String),
    #[error("pass {pass:?}: {what}")]
    Declaration { pass: String, what: String },
}

/// The crate's result.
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
