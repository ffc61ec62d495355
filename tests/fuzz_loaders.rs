//! Structured mutation fuzzing of the file loaders (issue 13) on stable
//! Rust: glTF (.glb, .gltf + .bin, .gltf with a data: URI), OpenEXR and
//! .npy. The property: every mutated input loads (and then satisfies the
//! loader's invariants) or is refused with an error; nothing panics, asks
//! for more than `ALLOC_LIMIT` in one allocation, or runs longer than
//! `SLOW` (see `fuzz/harness.rs`).
//!
//! CI runs a fixed seed and a fixed number of cases per format. For a
//! longer run, by the clock, with the same mutators:
//!
//!     DIROCC_FUZZ_SECONDS=600 cargo test --release --test fuzz_loaders -- --nocapture
//!
//! (`DIROCC_FUZZ_SEED=N` picks another stream). Each finding's input is
//! saved under `target/fuzz-findings/`; once its loader is fixed it goes to
//! `tests/fuzz_corpus/` with a line in that folder's README, and
//! `corpus_replays` loads it on every run.

#[path = "fuzz/exr.rs"]
mod exr_inputs;
#[path = "fuzz/gltf.rs"]
mod gltf_inputs;
#[path = "fuzz/harness.rs"]
mod harness;
#[path = "fuzz/npy.rs"]
mod npy_inputs;

use dirocc::env::EnvMap;
use dirocc::scene::Scene;
use harness::{Budget, Outcome, Rng, Tally};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

#[global_allocator]
static ALLOCATOR: harness::Tracking = harness::Tracking;

/// The allocation peak is process-wide: one case at a time.
static SERIAL: Mutex<()> = Mutex::new(());

/// The formats a `DIROCC_FUZZ_SECONDS` budget is split over.
const FORMATS: u32 = 3;

// ---- loading with invariants ----

/// A loaded scene must be what the renderer relies on: whole triangles,
/// indices in range, finite positions and unit normals, finite transforms.
fn load_scene(path: &Path) -> Result<(), String> {
    let scene = Scene::load(path).map_err(|e| e.to_string())?;
    assert!(scene.triangle_count() > 0, "a loaded scene has triangles");
    for m in &scene.meshes {
        assert_eq!(m.indices.len() % 3, 0, "{}: whole triangles", m.name);
        assert_eq!(m.normals.len(), m.positions.len(), "{}: one normal per position", m.name);
        assert!(m.indices.iter().all(|&i| (i as usize) < m.positions.len()), "{}: indices in range", m.name);
        assert!(m.positions.iter().flatten().all(|v| v.is_finite()), "{}: finite positions", m.name);
        for n in &m.normals {
            let len = glam::Vec3::from(*n).length();
            // The loader divides by the f32 length (`unit_or_fallback`, for
            // lengths above 1e-20): squares down to 1e-40 are subnormal, at
            // most 1.4e-45 / 1e-40 = 1.4e-5 off relative, so the unit vector
            // is within ~1e-5 of length 1, plus a few ulp: 1e-4 is 10×.
            assert!((len - 1.0).abs() < 1e-4, "{}: normal {n:?} is not unit", m.name);
        }
    }
    for inst in &scene.instances {
        assert!(inst.mesh < scene.meshes.len() && inst.transform.is_finite(), "{}", inst.name);
    }
    Ok(())
}

/// A loaded map has w·h finite, non-negative texels within the size limit.
fn load_env(path: &Path) -> Result<(), String> {
    let env = EnvMap::load_exr(path).map_err(|e| e.to_string())?;
    let (w, h) = (env.width as usize, env.height as usize);
    assert!(w > 0 && h > 0 && w * h <= dirocc::env::MAX_TEXELS, "{w}x{h}");
    assert_eq!(env.texels.len(), w * h);
    assert!(env.texels.iter().flatten().all(|v| v.is_finite() && *v >= 0.0), "clamped texels");
    Ok(())
}

/// Loaded rows are the M the header states (read here on its own, as an
/// integer of any size) and fit in the file.
fn load_npy(path: &Path) -> Result<(), String> {
    let rows = dirocc::npy::read_f32_rows3(path)?;
    let bytes = std::fs::read(path).unwrap();
    assert!(rows.len() * 12 <= bytes.len(), "{} rows from a {}-byte file", rows.len(), bytes.len());
    let text = String::from_utf8_lossy(&bytes);
    let stated = text.split("'shape':").nth(1).and_then(|s| {
        let digits: String =
            s.trim_start().trim_start_matches('(').trim_start().chars().take_while(char::is_ascii_digit).collect();
        digits.parse::<u128>().ok()
    });
    assert_eq!(stated, Some(rows.len() as u128), "rows read vs the header's M");
    Ok(())
}

// ---- writing a case and judging it ----

/// Writes a glTF case into `dir` (main file `current.glb` or
/// `current.gltf`, sidecar beside it) and loads it.
fn gltf_case(
    dir: &Path,
    container: gltf_inputs::Container,
    files: &gltf_inputs::Files,
) -> (PathBuf, (Outcome, Duration)) {
    let ext = if container == gltf_inputs::Container::Glb { "glb" } else { "gltf" };
    let path = dir.join(format!("current.{ext}"));
    std::fs::write(&path, &files.main).unwrap();
    let sidecar = dir.join(gltf_inputs::SIDECAR);
    match &files.sidecar {
        Some(bin) => std::fs::write(&sidecar, bin).unwrap(),
        None => drop(std::fs::remove_file(&sidecar)),
    }
    let outcome = harness::run_case(&path, || load_scene(&path));
    (path, outcome)
}

/// Keeps a finding's files under target/fuzz-findings/ (named by format and
/// case number) and returns the main file's path.
fn save_finding(path: &Path, name: &str) -> PathBuf {
    let dir = harness::findings_dir();
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("bin");
    let to = dir.join(format!("{name}.{ext}"));
    std::fs::copy(path, &to).unwrap();
    let sidecar = path.with_file_name(gltf_inputs::SIDECAR);
    if ext == "gltf" && sidecar.exists() {
        std::fs::copy(&sidecar, dir.join(gltf_inputs::SIDECAR)).unwrap();
    }
    to
}

/// The CI run of a format (fixed seed): its number of random cases, and the
/// shares of all its cases that loaded and that were refused, as measured.
struct Ci {
    iterations: usize,
    loaded: f64,
    refused: f64,
}

/// Half the measured share of each kind: another seed or a longer run by
/// the clock draws the same mutators and stays near the measured mix; a
/// mutator that ruins every case (nothing loads) or changes nothing
/// (only the truncations are refused, under 2 % of the cases) does not.
const MIX_MARGIN: f64 = 0.5;

fn finish(format: &str, tally: &Tally, start: Instant, measured: &Ci) {
    tally.report(format, start.elapsed());
    assert!(
        tally.findings.is_empty(),
        "{} finding(s) for {format}; first ones:\n{}",
        tally.findings.len(),
        tally.findings.iter().take(12).cloned().collect::<Vec<_>>().join("\n")
    );
    // Both kinds, in about the measured mix: the property "loads or is
    // refused" holds trivially for inputs that never reach the loader's
    // checks (all refused at the magic) or never leave its happy path.
    let n = tally.iterations.max(1) as f64;
    for (kind, count, want, lost) in [
        ("loaded", tally.loaded, measured.loaded, "reach a loadable input"),
        ("refused", tally.refused, measured.refused, "break the input"),
    ] {
        let share = count as f64 / n;
        assert!(
            share >= MIX_MARGIN * want,
            "{format}: {count} of {} cases {kind} ({:.1} %), measured {:.1} %: the mutations no longer {lost}",
            tally.iterations,
            100.0 * share,
            100.0 * want
        );
    }
}

/// Runs byte-vector cases for one single-file format: every seed loads, a
/// truncation sweep over every seed, then random mutations to the budget.
fn fuzz_single_file(
    format: &str,
    ext: &str,
    salt: u64,
    ci: Ci,
    seeds: Vec<Vec<u8>>,
    mutate: fn(&mut Rng, &mut Vec<u8>),
    load: fn(&Path) -> Result<(), String>,
) {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    harness::install();
    let dir = harness::scratch(format);
    let path = dir.join(format!("current.{ext}"));
    let mut tally = Tally::default();
    let start = Instant::now();
    let run = |bytes: &[u8], label: String, tally: &mut Tally| {
        std::fs::write(&path, bytes).unwrap();
        let outcome = harness::run_case(&path, || load(&path));
        tally.add(&label, outcome, || save_finding(&path, &label));
    };
    for (i, seed) in seeds.iter().enumerate() {
        std::fs::write(&path, seed).unwrap();
        load(&path).unwrap_or_else(|e| panic!("{format} seed {i} does not load: {e}"));
        for keep in harness::truncation_lengths(seed.len(), 120) {
            run(&seed[..keep], format!("{format}-seed{i}-truncated-{keep}"), &mut tally);
        }
    }
    let mut rng = Rng::new(harness::seed(salt));
    let budget = Budget::for_format(ci.iterations, FORMATS);
    let mut n = 0;
    while budget.more(n) {
        let which = rng.below(seeds.len());
        let mut bytes = seeds[which].clone();
        for _ in 0..1 + rng.below(3) {
            mutate(&mut rng, &mut bytes);
        }
        run(&bytes, format!("{format}-{n}"), &mut tally);
        n += 1;
    }
    std::fs::remove_dir_all(&dir).ok();
    finish(format, &tally, start, &ci);
}

#[test]
fn gltf_loader_survives_mutations() {
    use gltf_inputs::Container;
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    harness::install();
    let dir = harness::scratch("gltf");
    let containers = [Container::Glb, Container::GltfWithBin, Container::GltfDataUri];
    let mut tally = Tally::default();
    let start = Instant::now();
    let judge = |container, files: &gltf_inputs::Files, label: String, tally: &mut Tally| {
        let (path, outcome) = gltf_case(&dir, container, files);
        tally.add(&label, outcome, || save_finding(&path, &label));
    };

    // The seed loads in every container; then truncations of each.
    let bin = gltf_inputs::seed_bin();
    for container in containers {
        let files = gltf_inputs::assemble(container, gltf_inputs::seed_json(bin.len()), bin.clone());
        let (path, outcome) = gltf_case(&dir, container, &files);
        assert_eq!(outcome.0, Ok(harness::Verdict::Loaded), "{container:?} seed ({})", path.display());
        for keep in harness::truncation_lengths(files.main.len(), 150) {
            let cut = gltf_inputs::Files { main: files.main[..keep].to_vec(), sidecar: files.sidecar.clone() };
            judge(container, &cut, format!("gltf-{container:?}-truncated-{keep}"), &mut tally);
        }
        if let Some(sidecar) = &files.sidecar {
            for keep in 0..sidecar.len() {
                let cut = gltf_inputs::Files { main: files.main.clone(), sidecar: Some(sidecar[..keep].to_vec()) };
                judge(container, &cut, format!("gltf-bin-truncated-{keep}"), &mut tally);
            }
        }
    }

    let mut rng = Rng::new(harness::seed(0x6c7f));
    // Measured (seed 13): 1766 loaded, 29031 refused of 30797 cases.
    let ci = Ci { iterations: 30_000, loaded: 0.057, refused: 0.943 };
    let budget = Budget::for_format(ci.iterations, FORMATS);
    let mut n = 0;
    while budget.more(n) {
        let container = *rng.pick(&containers);
        let files = gltf_inputs::case(&mut rng, container);
        judge(container, &files, format!("gltf-{n}"), &mut tally);
        n += 1;
    }
    std::fs::remove_dir_all(&dir).ok();
    finish("gltf", &tally, start, &ci);
}

#[test]
fn exr_loader_survives_mutations() {
    // Measured (seed 13): 14798 loaded, 47316 refused of 62114 cases.
    let ci = Ci { iterations: 60_000, loaded: 0.238, refused: 0.762 };
    fuzz_single_file("exr", "exr", 0xe8, ci, exr_inputs::seeds(), exr_inputs::mutate, load_env);
}

#[test]
fn npy_reader_survives_mutations() {
    // Measured (seed 13): 19876 loaded, 180676 refused of 200552 cases.
    let ci = Ci { iterations: 200_000, loaded: 0.099, refused: 0.901 };
    fuzz_single_file("npy", "npy", 0x9e, ci, npy_inputs::seeds(), npy_inputs::mutate, load_npy);
}

/// Every input that once broke a loader (`tests/fuzz_corpus/`, listed in
/// its README with what it broke) is now refused cleanly.
#[test]
fn corpus_replays() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    harness::install();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_corpus");
    let readme = std::fs::read_to_string(dir.join("README.md")).expect("tests/fuzz_corpus/README.md");
    let mut replayed = 0;
    let mut findings = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let load: fn(&Path) -> Result<(), String> = match path.extension().and_then(|e| e.to_str()) {
            Some("glb" | "gltf") => load_scene,
            Some("exr") => load_env,
            Some("npy") => load_npy,
            // README.md and .bin sidecars of .gltf entries.
            _ => continue,
        };
        assert!(readme.contains(&format!("`{name}`")), "{name} has no line in tests/fuzz_corpus/README.md");
        // Each is a corrupt file: refused with an error of the loader's own
        // (not a dependency's panic that the loader's net caught).
        match harness::run_case(&path, || load(&path)).0 {
            Ok(harness::Verdict::Refused) => {}
            other => findings.push(format!("{name}: {other:?}, expected a clean refusal")),
        }
        replayed += 1;
    }
    println!("fuzz corpus: {replayed} inputs replayed");
    assert!(findings.is_empty(), "{}", findings.join("\n"));
    // Every file the README lists was replayed: none is missing from the
    // folder (two .npy entries once were, ignored by git's `*.npy`).
    let listed = readme_entries(&readme);
    assert!(listed.len() >= 7, "README lists {} corpus files: {listed:?}", listed.len());
    let input = |n: &String| !n.ends_with(".bin");
    assert_eq!(replayed, listed.iter().filter(|n| input(n)).count(), "inputs replayed vs listed: {listed:?}");
}

/// The file names in the first column of tests/fuzz_corpus/README.md's table.
fn readme_entries(readme: &str) -> Vec<String> {
    readme
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split_once('`'))
        .map(|(name, _)| name.to_string())
        .collect()
}

/// Each corpus file the README lists is in the folder and would be
/// committed: git does not ignore it (`*.npy` in .gitignore once kept two
/// entries out of every clone, so `corpus_replays` never saw them).
#[test]
fn corpus_readme_names_files_that_are_committed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("tests/fuzz_corpus/README.md")).unwrap();
    let listed = readme_entries(&readme);
    assert!(!listed.is_empty(), "no corpus files listed in tests/fuzz_corpus/README.md");
    let relative: Vec<String> = listed.iter().map(|n| format!("tests/fuzz_corpus/{n}")).collect();
    for path in &relative {
        assert!(root.join(path).is_file(), "{path} is listed in the corpus README but absent");
    }
    if !root.join(".git").exists() {
        println!("{} is not a git checkout: the ignore rules are not checked", root.display());
        return;
    }
    // `git check-ignore` prints the paths its rules ignore (exit 0), none (exit 1).
    let run = std::process::Command::new("git")
        .current_dir(root)
        .args(["check-ignore", "--no-index", "--"])
        .args(&relative)
        .output()
        .expect("git (this is a git checkout)");
    let ignored = String::from_utf8_lossy(&run.stdout);
    assert_eq!(
        run.status.code(),
        Some(1),
        "git ignores corpus files:\n{ignored}{}",
        String::from_utf8_lossy(&run.stderr)
    );
}
