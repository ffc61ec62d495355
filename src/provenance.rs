//! Where a profile's numbers came from (design.md §6 `provenance` and
//! `device`): the build (crate version, git commit, embedded by `build.rs`),
//! the date, the host CPU and the Vulkan device and driver. Two profiles
//! are comparable only as far as these agree; `dirocc profile-diff` lists
//! what differs.

#[cfg(feature = "cli")]
use serde_json::{json, Value};

/// The git commit the binary was built from ("unknown" outside a checkout).
pub const GIT_COMMIT: &str = env!("DIROCC_GIT_COMMIT");
/// "true" when src/, shaders/, build.rs or Cargo.* differed from that
/// commit at build time, "false", or "unknown".
pub const GIT_DIRTY: &str = env!("DIROCC_GIT_DIRTY");
/// Hash of the embedded shaders' sources (`shader_source::source_hash`).
pub const EMBEDDED_SHADER_HASH: &str = env!("DIROCC_SHADER_SOURCE_HASH");

/// The build, the date and the host, as the profile's `provenance` object.
#[cfg(feature = "cli")]
pub fn provenance_json() -> Value {
    let now = jiff::Timestamp::now();
    // Whole seconds: RFC 3339 as `2026-12-16T21:40:03Z`.
    let date = jiff::Timestamp::from_second(now.as_second()).unwrap_or(now);
    json!({
        "crate_version": env!("CARGO_PKG_VERSION"),
        "git_commit": GIT_COMMIT,
        "git_dirty": GIT_DIRTY,
        "date_utc": date.to_string(),
        "os": std::env::consts::OS,
        "cpu": {"model": cpu_model(), "threads": cpu_threads()},
    })
}

/// The first `model name` of /proc/cpuinfo (Linux), else "unknown".
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|s| model_name(&s)).unwrap_or_else(|| "unknown".into())
}

fn model_name(cpuinfo: &str) -> Option<String> {
    cpuinfo.lines().find_map(|l| {
        let (key, value) = l.split_once(':')?;
        (key.trim() == "model name").then(|| value.trim().to_string())
    })
}

/// Threads this process may run at once (affinity and cgroup quotas
/// included), 0 when the platform cannot say.
pub fn cpu_threads() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_model_is_the_first_model_name() {
        let text = "processor\t: 0\nvendor_id\t: GenuineIntel\nmodel name\t: Intel(R) Xeon(R) CPU @ 2.20GHz\n\
                    processor\t: 1\nmodel name\t: other\n";
        assert_eq!(model_name(text).as_deref(), Some("Intel(R) Xeon(R) CPU @ 2.20GHz"));
        assert_eq!(model_name("processor : 0\n"), None);
    }

    #[test]
    fn build_script_and_shader_dir_hash_the_same_sources_alike() {
        // build.rs hashed shaders/ with the same function `--shader-dir` uses.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
        assert_eq!(crate::shader_source::source_hash(&dir).unwrap(), EMBEDDED_SHADER_HASH);
        assert!(EMBEDDED_SHADER_HASH.starts_with("fnv1a64:"));
    }
}
