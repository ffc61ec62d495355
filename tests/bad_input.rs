//! Bad input at the command line (issue 13): each case runs the binary as a
//! child under a timeout, so a regression that blocks (a FIFO read) fails the
//! test instead of hanging it, and checks that the error names the flag or
//! file and the fault, and that nothing was written: neither `--out` nor
//! the reports, sidecars and `.partial` files the command would write.

mod common;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

const TIMEOUT: Duration = Duration::from_secs(20);

struct Run {
    status: ExitStatus,
    stdout: String,
    stderr: String,
    args: Vec<String>,
    /// Every file the command would write, and what was there before it ran.
    outputs: Vec<(PathBuf, Option<Entry>)>,
}

/// What a path held: a directory, or a file of that length and time.
#[derive(Debug, PartialEq)]
enum Entry {
    Dir,
    File(u64, Option<std::time::SystemTime>),
}

/// What `path` holds now (through symbolic links; a dangling one holds nothing).
fn entry(path: &Path) -> Option<Entry> {
    let m = std::fs::metadata(path).ok()?;
    Some(if m.is_dir() { Entry::Dir } else { Entry::File(m.len(), m.modified().ok()) })
}

/// The value of `flag` in `args`.
fn flag_value<'a>(args: &'a [String], flag: &str) -> Option<&'a str> {
    args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).map(String::as_str)
}

/// `name.suffix` beside `path` for `path` = `name.ext` (as `reference` names
/// its sidecars).
fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let stem = path.file_stem().unwrap().to_string_lossy();
    path.with_file_name(format!("{stem}.{suffix}"))
}

/// The temporary file each output is staged in (src/app/output.rs):
/// `.NAME.partial` beside the file, and beside a symbolic link's target.
fn partials(path: &Path) -> Vec<PathBuf> {
    let partial = |p: &Path| p.file_name().map(|n| p.with_file_name(format!(".{}.partial", n.to_string_lossy())));
    let mut out: Vec<PathBuf> = partial(path).into_iter().collect();
    if let Ok(target) = std::fs::read_link(path) {
        out.extend(partial(&path.parent().unwrap_or(Path::new(".")).join(target)));
    }
    out
}

/// Everything the command `args` would write: `--out` (which a refusal
/// case must pass, else the default `out/` would be checked, shared by
/// every test), `--profile`, `--trace` and `--lights`, the sidecars its
/// command writes beside `--out` (voxelize's `.json`, the reference's
/// standard error and summary), and the `.partial` file each is staged in.
fn outputs_of(args: &[String]) -> Vec<PathBuf> {
    let Some(out) = flag_value(args, "--out").map(PathBuf::from) else { return Vec::new() };
    let mut files = vec![out.clone()];
    files.extend(["--profile", "--trace", "--lights"].iter().filter_map(|f| flag_value(args, f)).map(PathBuf::from));
    match args.first().map(String::as_str) {
        Some("voxelize") => files.push(out.with_extension("json")),
        Some("reference") => files.extend([sibling(&out, "stderr.exr"), sibling(&out, "json")]),
        _ => {}
    }
    let staged: Vec<PathBuf> = files.iter().flat_map(|f| partials(f)).collect();
    files.extend(staged);
    files
}

fn dirocc(args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_dirocc"));
    cmd.args(args).env("RUST_BACKTRACE", "0");
    cmd
}

/// Waits up to `TIMEOUT` for `child`, killing it and failing past that.
fn wait_or_kill(child: &mut Child, what: &str) -> ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if start.elapsed() > TIMEOUT {
            child.kill().ok();
            child.wait().ok();
            panic!("{what}: still running after {TIMEOUT:?}; killed");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Drains a pipe on its own thread so that the child never blocks on a full one.
fn drain(pipe: Option<impl Read + Send + 'static>) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let mut text = String::new();
        if let Some(mut p) = pipe {
            let mut bytes = Vec::new();
            p.read_to_end(&mut bytes).ok();
            text = String::from_utf8_lossy(&bytes).into_owned();
        }
        text
    })
}

fn run(args: &[&str]) -> Run {
    let what = format!("dirocc {}", args.join(" "));
    let args_owned: Vec<String> = args.iter().map(|a| a.to_string()).collect();
    let outputs = outputs_of(&args_owned).into_iter().map(|p| (p.clone(), entry(&p))).collect();
    let mut child = dirocc(args).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let (out, err) = (drain(child.stdout.take()), drain(child.stderr.take()));
    let status = wait_or_kill(&mut child, &what);
    Run { status, stdout: out.join().unwrap(), stderr: err.join().unwrap(), args: args_owned, outputs }
}

/// Runs `args` with stdout closed before anything is printed (`dirocc … |
/// true`): no panic, exit 0.
fn run_into_closed_pipe(args: &[&str]) {
    let what = format!("dirocc {}", args.join(" "));
    let mut child = dirocc(args).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    drop(child.stdout.take());
    let err = drain(child.stderr.take());
    let status = wait_or_kill(&mut child, &what);
    let err = err.join().unwrap();
    assert!(!err.contains("panicked"), "{what}: panicked:\n{err}");
    assert!(status.success(), "{what}: exit {status:?}\n{err}");
}

/// A fresh output path under the test directory, removed if a previous run left it.
fn out_path(name: &str) -> PathBuf {
    let p = common::temp_path(name);
    let _ = std::fs::remove_file(&p);
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Exit status 1 (an `error:` line, not a panic or a signal), every `wanted`
/// piece in stderr, none of `unwanted`, and nothing written: each output
/// the command would write (`outputs_of`: `--out`, reports, sidecars and
/// their `.partial` files) holds what it held before the run.
fn assert_refused(r: &Run, wanted: &[&str], unwanted: &[&str]) {
    let err = &r.stderr;
    assert_eq!(r.status.code(), Some(1), "exit {:?} (a signal if None)\nstderr:\n{err}", r.status);
    assert!(err.contains("error: "), "no error line:\n{err}");
    assert!(!err.contains("panicked"), "panicked:\n{err}");
    for w in wanted {
        assert!(err.contains(w), "stderr lacks {w:?}:\n{err}");
    }
    for u in unwanted {
        assert!(!err.contains(u), "stderr has {u:?}:\n{err}");
    }
    assert!(flag_value(&r.args, "--out").is_some(), "a refusal case passes --out to check: {:?}", r.args);
    for (path, before) in &r.outputs {
        let now = entry(path);
        // A directory named as an output stays one (its time changes with its entries).
        let same = match (before, &now) {
            (Some(Entry::Dir), Some(Entry::Dir)) => true,
            _ => *before == now,
        };
        assert!(same, "{} was written on failure ({before:?}, now {now:?}); {}", path.display(), r.args.join(" "));
    }
}

const SMALL: [&str; 8] = ["--width", "32", "--height", "18", "--voxels", "32", "--trace-scale", "1"];

fn render_args<'a>(extra: &[&'a str], out: &'a Path) -> Vec<&'a str> {
    let mut args = vec!["render"];
    args.extend_from_slice(&SMALL);
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--out", s(out)]);
    args
}

// 1. `generated:N` is bounded before anything is allocated.

#[test]
fn generated_scene_count_is_bounded() {
    let out = out_path("generated-huge.png");
    let r = run(&render_args(&["--scene", "generated:18446744073709551615"], &out));
    assert_refused(&r, &["generated:18446744073709551615", "at most 20000000 triangles"], &["glTF"]);

    let out = out_path("generated-voxelize.npy");
    let r = run(&["voxelize", "--reference", "--voxels", "32", "--scene", "generated:20000001", "--out", s(&out)]);
    assert_refused(&r, &["generated:20000001", "at most 20000000 triangles"], &[]);
}

// 2. Paths that are not regular files are refused before they are opened.

fn fifo(name: &str) -> PathBuf {
    let path = common::temp_path(name);
    let _ = std::fs::remove_file(&path);
    let status = Command::new("mkfifo").arg(&path).status().expect("mkfifo (coreutils)");
    assert!(status.success(), "mkfifo {}: {status}", path.display());
    path
}

#[test]
fn fifo_scene_is_refused_without_blocking() {
    let pipe = fifo("scene-fifo.glb");
    let out = out_path("scene-fifo.png");
    let r = run(&render_args(&["--scene", s(&pipe)], &out));
    std::fs::remove_file(&pipe).ok();
    assert_refused(&r, &["scene", s(&pipe), "is not a regular file (a FIFO)"], &[]);
}

#[test]
fn fifo_env_is_refused_without_blocking() {
    let pipe = fifo("env-fifo.exr");
    let out = out_path("env-fifo.png");
    let r = run(&render_args(&["--env", s(&pipe)], &out));
    assert_refused(&r, &["env", s(&pipe), "is not a regular file (a FIFO)"], &[]);

    let out = out_path("env-fifo.npz");
    let r = run(&["prefilter", "--reference", "--env", s(&pipe), "--out", s(&out)]);
    std::fs::remove_file(&pipe).ok();
    assert_refused(&r, &["env", s(&pipe), "is not a regular file (a FIFO)"], &[]);
}

#[test]
fn directory_scene_and_env_are_refused() {
    let dir = common::temp_path("not-a-file.d");
    std::fs::create_dir_all(&dir).unwrap();
    let out = out_path("dir-scene.png");
    let r = run(&render_args(&["--scene", s(&dir)], &out));
    assert_refused(&r, &["scene", s(&dir), ": is a directory"], &["os error"]);

    let out = out_path("dir-env.png");
    let r = run(&render_args(&["--env", s(&dir)], &out));
    assert_refused(&r, &["env", s(&dir), ": is a directory"], &["os error"]);
}

// 3. and 4. Camera vectors: negative components parse; bad ones are named.

#[test]
fn negative_vector_components_are_accepted() {
    let out = out_path("negative.png");
    let r = run(&render_args(
        &["--method", "none", "--eye", "-2.8,2.3,-4.4", "--target", "-0.3,0.5,-0.5", "--up", "-0,1,0"],
        &out,
    ));
    assert!(r.status.success(), "exit {:?}\nstdout:\n{}\nstderr:\n{}", r.status, r.stdout, r.stderr);
    assert!(out.exists(), "{} not written", out.display());
    std::fs::remove_file(&out).ok();

    // A value that is still not a vector is refused by clap, naming the flag.
    let out = out_path("negative-bad.png");
    let r = run(&render_args(&["--target", "-x,0,0"], &out));
    assert_eq!(r.status.code(), Some(2), "{:?}\n{}", r.status, r.stderr);
    assert!(r.stderr.contains("--target") && r.stderr.contains("\"-x\""), "{}", r.stderr);
    assert!(!out.exists());
}

/// `--width 0` used to say only "image size 0x18 is outside 1..=16384"
/// (no flag named) and `--height -5` "unexpected argument '-5'": both are
/// refused by clap now, naming the flag and the range.
#[test]
fn image_size_flags_are_named() {
    let out = out_path("size.png");
    for (flag, value) in [("--width", "0"), ("--height", "-5"), ("--width", "1000000")] {
        let r = run(&["render", "--voxels", "32", flag, value, "--out", s(&out)]);
        assert_eq!(r.status.code(), Some(2), "{flag} {value}: {:?}\n{}", r.status, r.stderr);
        for want in [flag, value, "expected 1 to 16384"] {
            assert!(r.stderr.contains(want), "{flag} {value}: stderr lacks {want:?}:\n{}", r.stderr);
        }
        assert!(!r.stderr.contains("unexpected argument"), "{}", r.stderr);
        assert!(!out.exists());
    }
}

#[test]
fn zero_up_vector_is_called_zero() {
    let out = out_path("zero-up.png");
    let r = run(&render_args(&["--up", "0,0,0"], &out));
    assert_refused(&r, &["camera up vector", "zero"], &["parallel"]);
}

#[test]
fn out_of_range_camera_vector_is_named() {
    for (flag, value, name) in [
        ("--eye", "1e30,0,0", "camera eye"),
        ("--target", "0,-1e30,0", "camera target"),
        ("--up", "0,1e30,0", "camera up"),
    ] {
        let out = out_path("far.png");
        let r = run(&render_args(&[flag, value], &out));
        assert_refused(&r, &[name, "out of range", "1e18"], &["view matrix"]);
    }
}

// 5. A closed stdout ends `graph` quietly.

#[test]
fn graph_to_a_closed_pipe_does_not_panic() {
    for dot in [true, false] {
        let out = out_path("graph.png");
        let mut args = vec!["graph"];
        if dot {
            args.push("--dot");
        }
        args.extend_from_slice(&["--out", s(&out)]);
        // The reader goes away before the graph is printed (`dirocc graph --dot | true`);
        // `| head -1` does the same once the output outgrows the pipe's buffer.
        run_into_closed_pipe(&args);
        assert!(!out.exists(), "graph wrote {}", out.display());
    }

    // Reading the first line, then closing (`dirocc graph --dot | head -1`).
    let mut child =
        dirocc(&["graph", "--dot"]).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let err = drain(child.stderr.take());
    let mut line = String::new();
    std::io::BufRead::read_line(&mut std::io::BufReader::new(child.stdout.take().unwrap()), &mut line).unwrap();
    let status = wait_or_kill(&mut child, "dirocc graph --dot | head -1");
    let err = err.join().unwrap();
    assert_eq!(line.trim_end(), "digraph frame {");
    assert!(!err.contains("panicked"), "panicked:\n{err}");
    assert_ne!(status.code(), Some(101), "{status:?}\n{err}");
}

// 6. `rust-version` is at least every locked dependency's.

/// `1.88` as `[1, 88, 0]`, so that it compares equal to `1.88.0`.
fn version(text: &str) -> [u32; 3] {
    let mut v = [0; 3];
    for (slot, part) in v.iter_mut().zip(text.split('.')) {
        *slot = part.trim().parse().unwrap_or(0);
    }
    v
}

/// A cargo command: the cargo running the tests (`CARGO`), else `cargo`.
fn cargo(args: &[&str]) -> std::process::Output {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let run = Command::new(&cargo).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{} {}: {:?}\n{err}", cargo.to_string_lossy(), args.join(" "), run.status);
    run
}

/// Every locked package that builds on this host, as cargo itself reads
/// its manifest (registry sources, vendored or git, wherever cargo keeps
/// them): `cargo metadata --offline` fails, and so does this test, if one
/// is missing, where reading `$CARGO_HOME/registry/src` by hand skipped
/// the absent ones (and returned, passing, when it found none).
#[test]
fn rust_version_covers_the_locked_dependencies() {
    let version_info = String::from_utf8(cargo(&["-vV"]).stdout).unwrap();
    let host = version_info.lines().find_map(|l| l.strip_prefix("host: ")).expect("cargo -vV names the host");
    let meta = cargo(&["metadata", "--offline", "--locked", "--format-version", "1", "--filter-platform", host]);
    let meta: serde_json::Value = serde_json::from_slice(&meta.stdout).unwrap();
    let packages = meta["packages"].as_array().unwrap();
    let ours = packages
        .iter()
        .find(|p| p["source"].is_null() && p["name"] == "dirocc")
        .and_then(|p| p["rust_version"].as_str())
        .expect("Cargo.toml declares rust-version");
    let (mut checked, mut newest): (usize, Option<([u32; 3], String)>) = (0, None);
    for p in packages.iter().filter(|p| !p["source"].is_null()) {
        checked += 1;
        if let Some(rv) = p["rust_version"].as_str() {
            if newest.as_ref().is_none_or(|(v, _)| version(rv) > *v) {
                newest = Some((
                    version(rv),
                    format!(
                        "{} {} (rust-version {rv})",
                        p["name"].as_str().unwrap_or("?"),
                        p["version"].as_str().unwrap_or("?")
                    ),
                ));
            }
        }
    }
    // The lean library alone locks ash, glam, bytemuck and more.
    assert!(checked >= 10, "only {checked} locked packages build on {host}");
    let (needed, by) = newest.expect("some dependency declares rust-version");
    println!("{checked} locked packages on {host}; the newest rust-version is {by}");
    assert!(version(ours) >= needed, "Cargo.toml: rust-version = {ours:?} is older than {by} needs");
}

// 7. Output paths are checked before any work: a directory, a missing
// folder, or two flags naming one file is refused and nothing is written
// (the image used to be written first, then `--profile DIR` failed, and
// `--profile X --out X` left JSON where the image was).

#[test]
fn output_paths_are_checked_before_rendering() {
    let out = out_path("checked.png");
    let dir = common::temp_path("an-output-dir");
    std::fs::create_dir_all(&dir).unwrap();
    let r = run(&render_args(&["--method", "none", "--profile", s(&dir)], &out));
    assert_refused(&r, &["--profile names a directory", "an-output-dir"], &[".partial"]);
    let r = run(&render_args(&["--method", "none", "--trace", s(&dir)], &out));
    assert_refused(&r, &["--trace names a directory"], &[]);

    let r = run(&render_args(&["--method", "none", "--profile", s(&out)], &out));
    assert_refused(&r, &["--out and --profile name the same file"], &[]);

    let missing = common::temp_path("no-such-folder").join("x.png");
    let r = run(&render_args(&["--method", "none"], &missing));
    assert_refused(&r, &["--out: the folder", "no-such-folder", "does not exist"], &[".partial"]);

    let png_dir = common::temp_path("a-directory.png");
    std::fs::create_dir_all(&png_dir).unwrap();
    let r = run(&render_args(&["--method", "none"], &png_dir));
    assert_refused(&r, &["--out names a directory"], &[]);
    let stray = png_dir.with_file_name(".a-directory.png.partial");
    assert!(!stray.exists(), "a stray {} was left", stray.display());
}

/// The same check in `voxelize` (its `.json` sidecar) and `prefilter`
/// (`--lights`): each used to write its main output and then fail.
#[test]
fn voxelize_and_prefilter_check_every_output_first() {
    let out = out_path("vox-checked.npy");
    let sidecar = out.with_extension("json");
    let _ = std::fs::remove_file(&sidecar);
    std::fs::create_dir_all(&sidecar).unwrap();
    let r = run(&["voxelize", "--reference", "--voxels", "32", "--out", s(&out)]);
    assert_refused(&r, &["the --out sidecar names a directory", "vox-checked.json"], &[]);
    std::fs::remove_dir(&sidecar).unwrap();

    let npz = out_path("pre-checked.npz");
    let dir = common::temp_path("lights-dir");
    std::fs::create_dir_all(&dir).unwrap();
    let env = format!("{}/assets/env/sky.exr", env!("CARGO_MANIFEST_DIR"));
    let r = run(&["prefilter", "--env", &env, "--lights", s(&dir), "--out", s(&npz)]);
    assert_refused(&r, &["--lights names a directory", "lights-dir"], &[]);
}

/// `dirocc render | true`: the report after the image must not panic on the
/// closed pipe (it did, exit 101, with the image already written).
#[test]
fn render_to_a_closed_pipe_does_not_panic() {
    let out = out_path("piped.png");
    run_into_closed_pipe(&render_args(&["--method", "none"], &out));
    assert!(out.exists(), "the image is written");
}

// 8. Outputs are written through symbolic links, and all or none.

/// `--out` through a symbolic link writes the file the link points to and
/// keeps the link (the temporary file used to be renamed onto the link,
/// replacing it with a plain file and leaving the target as it was).
#[cfg(unix)]
#[test]
fn out_through_a_symbolic_link_keeps_the_link() {
    let dir = common::temp_path("out-links");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("real")).unwrap();
    let link = dir.join("link.png");
    std::os::unix::fs::symlink("real/target.png", &link).unwrap();
    let r = run(&render_args(&["--method", "none"], &link));
    assert!(r.status.success(), "exit {:?}\n{}", r.status, r.stderr);
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link was replaced");
    let png = std::fs::read(dir.join("real/target.png")).expect("the link's target is written");
    assert!(png.starts_with(b"\x89PNG"), "the target holds no PNG");
    let names: Vec<_> = std::fs::read_dir(dir.join("real")).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, ["target.png"], "a stray file beside the target");
}

/// A `--trace` link that points into a missing folder used to fail after
/// the image and the profile were written; now nothing is written.
#[cfg(unix)]
#[test]
fn an_output_that_cannot_be_written_leaves_none_written() {
    let dir = common::temp_path("all-or-none");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (out, profile, trace) = (dir.join("image.png"), dir.join("profile.json"), dir.join("trace.json"));
    std::os::unix::fs::symlink("no-such-folder/trace.json", &trace).unwrap();
    let r = run(&render_args(&["--method", "none", "--profile", s(&profile), "--trace", s(&trace)], &out));
    assert_refused(&r, &["trace.json", "--trace: the folder", "no-such-folder", "does not exist"], &[]);
    assert!(!profile.exists(), "the profile was written");
}

/// Non-render commands name the user's path when its folder is missing,
/// never an internal `.partial` path (`reference` used to create the folder
/// and go on; `sweep` creates its report folder and names it if it cannot).
#[test]
fn missing_output_folders_are_named_for_every_command() {
    let missing = common::temp_path("no-such-output-folder");
    let env = format!("{}/assets/env/sky.exr", env!("CARGO_MANIFEST_DIR"));
    let cases: [(Vec<&str>, &str); 3] = [
        (vec!["voxelize", "--reference", "--voxels", "32", "--out"], "v.npy"),
        (vec!["prefilter", "--reference", "--env", &env, "--out"], "p.npz"),
        (["reference", "--spp", "1"].iter().chain(&SMALL).copied().chain(["--out"]).collect(), "r.exr"),
    ];
    for (mut args, name) in cases {
        let out = missing.join(name);
        args.push(s(&out));
        let r = run(&args);
        assert_refused(&r, &[s(&out), "the folder", "does not exist"], &[".partial"]);
        assert!(!missing.exists(), "{} created {}", args[0], missing.display());
    }
    let file = out_path("a-plain-file");
    std::fs::write(&file, "x").unwrap();
    let report = file.join("sweep");
    let r = run(&["sweep", "--out", s(&report)]);
    assert_refused(&r, &[s(&report)], &[".partial"]);
}

// 9. Scenes: URIs stay in the asset's folder; a scene needs triangles.

/// A `.gltf` in its own folder with one triangle whose buffer has `uri`
/// (`tri.bin` beside it holds the triangle); `nodes` places the mesh.
fn gltf_scene(tag: &str, uri: &str, nodes: &str) -> PathBuf {
    let dir = common::temp_path(tag);
    std::fs::create_dir_all(&dir).unwrap();
    let positions: [f32; 9] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let bin: Vec<u8> = positions.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(dir.join("tri.bin"), bin).unwrap();
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0]}}],"nodes":[{nodes}],
  "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
  "buffers":[{{"byteLength":36,"uri":"{uri}"}}],"bufferViews":[{{"buffer":0,"byteLength":36}}],
  "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}]}}"#
    );
    let path = dir.join("scene.gltf");
    std::fs::write(&path, json).unwrap();
    path
}

#[test]
fn gltf_uris_may_not_leave_the_asset_folder() {
    for uri in ["/etc/passwd", "../../../../etc/passwd", "file:///etc/passwd"] {
        let scene = gltf_scene("uri-escape", uri, r#"{"mesh":0}"#);
        let out = out_path("uri-escape.png");
        let r = run(&render_args(&["--method", "none", "--scene", s(&scene)], &out));
        assert_refused(&r, &[s(&scene), uri, "buffer 0"], &[]);
    }
    let scene = gltf_scene("uri-missing", "gone.bin", r#"{"mesh":0}"#);
    let out = out_path("uri-missing.png");
    let r = run(&render_args(&["--method", "none", "--scene", s(&scene)], &out));
    assert_refused(&r, &[s(&scene), s(&scene.with_file_name("gone.bin")), "does not exist"], &[]);
}

/// A file without triangles rendered the bare sky with exit 0; built-in
/// scenes (even `generated:0`) still render.
#[test]
fn scenes_without_triangles_are_refused() {
    let scene = gltf_scene("no-triangles", "tri.bin", "{}");
    let out = out_path("no-triangles.png");
    let r = run(&render_args(&["--method", "none", "--scene", s(&scene)], &out));
    assert_refused(&r, &[s(&scene), "no triangles"], &[]);

    let scene = gltf_scene("one-point", "tri.bin", r#"{"mesh":0,"scale":[0,0,0]}"#);
    let r = run(&render_args(&["--method", "none", "--scene", s(&scene)], &out));
    assert_refused(&r, &[s(&scene), "one point"], &[]);

    let r = run(&render_args(&["--method", "none", "--scene", "generated:0"], &out));
    assert!(r.status.success(), "generated:0: exit {:?}\n{}", r.status, r.stderr);
    std::fs::remove_file(&out).ok();
}

// 10. Environments: radiance within f32 sums, the lat-long shape.

fn write_env(name: &str, w: usize, h: usize, texel: impl Fn(usize, usize) -> f32 + Sync) -> PathBuf {
    let path = common::temp_path(name);
    exr::prelude::write_rgb_file(&path, w, h, |x, y| (texel(x, y), texel(x, y), texel(x, y))).unwrap();
    path
}

/// A 3e38 texel used to render NaN/Inf pixels with exit 0.
#[test]
fn env_radiance_beyond_the_bound_is_refused() {
    let env = write_env("hot.exr", 4, 2, |x, y| if (x, y) == (2, 1) { 3e38 } else { 1.0 });
    let out = out_path("hot.png");
    let r = run(&render_args(&["--method", "none", "--env", s(&env)], &out));
    assert_refused(&r, &[s(&env), "texel (2, 1)", "3e38", "overflow"], &[]);

    let dark = write_env("dark.exr", 4, 2, |_, _| -1.0);
    let r = run(&render_args(&["--method", "none", "--env", s(&dark)], &out));
    assert_refused(&r, &[s(&dark), "no texel has positive radiance"], &["inf%"]);
}

/// A map that is not 2:1 loads with a warning naming both shapes; a 1×1
/// map is a constant sky and loads silently.
#[test]
fn env_that_is_not_two_to_one_is_warned_about() {
    let square = write_env("square.exr", 4, 4, |_, _| 1.0);
    let out = out_path("square.png");
    let r = run(&render_args(&["--method", "none", "--env", s(&square)], &out));
    assert!(r.status.success(), "exit {:?}\n{}", r.status, r.stderr);
    assert!(r.stderr.contains(s(&square)) && r.stderr.contains("2:1") && r.stderr.contains("4×4"), "{}", r.stderr);

    let one = write_env("one.exr", 1, 1, |_, _| 1.0);
    let r = run(&render_args(&["--method", "none", "--env", s(&one)], &out));
    assert!(r.status.success(), "exit {:?}\n{}", r.status, r.stderr);
    assert!(!r.stderr.contains("WARN"), "a 1×1 map warned:\n{}", r.stderr);
    std::fs::remove_file(&out).ok();
}

// 11. Flags that cannot work are refused before any work, by one check
// that `render`, `graph` and the other commands share.

#[test]
fn debug_views_the_method_lacks_are_refused() {
    let out = out_path("debug-view.png");
    for (extra, wanted) in [
        (["--debug-view", "lights", "--method", "ao"], "lights are extracted only for --method multi, not ao"),
        (["--debug-view", "sector:0", "--method", "ao"], "sectors exist only for --method multi, not ao"),
        (["--debug-view", "sector:5", "--sectors", "5"], "--sectors 5 has sectors 0 to 4"),
        (["--debug-view", "voxels", "--debug-level", "99"], "--debug-level 99: --voxels 32 has mip levels 0 to 5"),
    ] {
        let r = run(&render_args(&extra, &out));
        assert_refused(&r, &[wanted], &[]);
        // `graph` takes the same flags and refuses the same way (and, like
        // render, writes nothing).
        let mut args = vec!["graph"];
        args.extend_from_slice(&SMALL);
        args.extend_from_slice(&extra);
        args.extend_from_slice(&["--out", s(&out)]);
        let r = run(&args);
        assert_refused(&r, &[wanted], &[]);
    }
    // The highest level of a 32³ grid is 5 (1³).
    let r = run(&render_args(&["--debug-view", "voxels", "--debug-level", "5"], &out));
    assert!(r.status.success(), "exit {:?}\n{}", r.status, r.stderr);
    std::fs::remove_file(&out).ok();
}

/// Each case passes the outputs a render would write, so that a refused
/// `graph` is seen to write none of them.
#[test]
fn graph_refuses_what_render_refuses() {
    let (png, tiff) = (out_path("graph-refused.png"), out_path("graph-refused.tiff"));
    let (profile, trace) = (out_path("graph-refused-profile.json"), out_path("graph-refused-trace.json"));
    for (extra, wanted) in [
        (vec!["--frames", "0", "--out", s(&png)], "--frames must be at least 1"),
        (vec!["--out", s(&tiff)], "output must end in .png"),
        (vec!["--trace-scale", "0.3", "--out", s(&png)], "0.3"),
    ] {
        let mut args = vec!["graph", "--profile", s(&profile), "--trace", s(&trace)];
        args.extend_from_slice(&extra);
        let r = run(&args);
        assert_refused(&r, &[wanted], &[]);
    }
}

/// `prefilter --at` took NaN and zero normals and sampled them.
#[test]
fn prefilter_refuses_nan_and_zero_normals() {
    let env = format!("{}/assets/env/sky.exr", env!("CARGO_MANIFEST_DIR"));
    for (row, what) in [([0.0f32, f32::NAN, 1.0], "is not finite"), ([0.0; 3], "is zero")] {
        let rows: Vec<u8> = [[0.0f32, 1.0, 0.0], row].iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
        let normals = common::temp_path("bad-normals.npy");
        std::fs::write(&normals, dirocc::npy::npy_bytes("<f4", &[2, 3], &rows)).unwrap();
        let out = out_path("bad-normals.npz");
        let r = run(&["prefilter", "--env", &env, "--at", s(&normals), "--out", s(&out)]);
        assert_refused(&r, &[s(&normals), "--at row 1", what], &[]);
    }
}

#[test]
fn motion_flags_are_named_with_their_fault() {
    for (flags, want) in [
        (&["--time-step", "-1"][..], &["--time-step -1", "expected"][..]),
        (&["--animate", "teapot:spin"][..], &["--animate teapot", "no node or instance", "\"sphere\""][..]),
        (&["--guard-step", "0"][..], &["--guard-step 0", "expected"][..]),
    ] {
        let out = out_path("motion.png");
        let r = run(&render_args(flags, &out));
        assert_refused(&r, want, &["unexpected argument"]);
    }
    // Refused while parsing (exit 2), naming the flag and the motion.
    let out = out_path("wobble.png");
    let r = run(&render_args(&["--animate", "sphere:wobble"], &out));
    assert_eq!(r.status.code(), Some(2), "{:?}\n{}", r.status, r.stderr);
    for want in ["--animate", "sphere:wobble", "neither spin nor orbit"] {
        assert!(r.stderr.contains(want), "stderr lacks {want:?}:\n{}", r.stderr);
    }
    assert!(!out.exists());
}

// 12. The viewer without a display it can open.

/// A `DISPLAY` naming no X server was reported as winit's "os error at
/// /root/.cargo/registry/…/winit-0.30.13/src/platform_impl/linux/mod.rs:788:
/// Failed to open connection to X server"; it names the display and the
/// ways to run headless now, exit 1.
#[test]
fn view_with_a_dead_display_names_it() {
    let display = ":31999";
    let mut cmd = dirocc(&["view", "--width", "32", "--height", "18", "--voxels", "32"]);
    let mut child =
        cmd.env("DISPLAY", display).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let err = drain(child.stderr.take());
    let status = wait_or_kill(&mut child, "dirocc view on a dead display");
    let err = err.join().unwrap();
    assert_eq!(status.code(), Some(1), "exit {status:?}\n{err}");
    for want in ["DISPLAY", display, "X server", "xvfb-run", "dirocc render"] {
        assert!(err.contains(want), "stderr lacks {want:?}:\n{err}");
    }
    for unwanted in [".cargo", "winit", "platform_impl", "panicked"] {
        assert!(!err.contains(unwanted), "stderr has {unwanted:?}:\n{err}");
    }
}

// 13. Scene scale: what f32 positions can resolve.

/// A node scaled by 1e-5 rendered bare sky with exit 0: the camera that
/// frames a scene never came closer than 1e-3 to it, so the triangle was a
/// hundredth of the view. The renderer is otherwise scale-free (a 1e-5
/// scene seen from a scaled camera matched the unit one), so the framed
/// render of the tiny scene is now the unit scene's, up to edge pixels.
#[test]
fn a_tiny_scene_at_the_origin_is_framed_like_the_unit_scene() {
    let images: Vec<Vec<[f32; 4]>> = ["1", "1e-5"]
        .iter()
        .map(|scale| {
            let node = format!(r#"{{"mesh":0,"scale":[{scale},{scale},{scale}]}}"#);
            let scene = gltf_scene(&format!("scale-{scale}"), "tri.bin", &node);
            let out = out_path(&format!("scale-{scale}.exr"));
            let r = run(&[
                "render",
                "--width",
                "64",
                "--height",
                "36",
                "--method",
                "none",
                "--scene",
                s(&scene),
                "--out",
                s(&out),
            ]);
            assert!(r.status.success(), "scale {scale}: exit {:?}\n{}", r.status, r.stderr);
            let (_, _, px) = dirocc::accuracy::cache::read_exr_rgba(&out).unwrap();
            std::fs::remove_file(&out).ok();
            px
        })
        .collect();
    // Both framed at all: the triangle covers pixels (alpha 1) in each.
    // Measured 221 of the 2304 at both scales; bound: half.
    for (scale, px) in ["1", "1e-5"].iter().zip(&images) {
        let covered = px.iter().filter(|p| p[3] == 1.0).count();
        assert!(covered >= 221 / 2, "scale {scale}: the triangle covers {covered} pixels");
    }
    // Measured: before the fix 176 pixels differed by more than 0.02 in a
    // channel (the tiny scene unframed), after it 0; bound 20 for edge
    // pixels where another device rounds the two scales differently.
    let differ = images[0].iter().zip(&images[1]).filter(|(a, b)| (0..3).any(|c| (a[c] - b[c]).abs() > 0.02)).count();
    assert!(differ <= 20, "{differ} of {} pixels differ between the unit and the 1e-5 scene", images[0].len());
}

/// A scene far smaller than its distance from the origin cannot be held
/// by f32 positions (a 1 cm triangle 100 m out rendered values of 18148);
/// one below 1e-8 in all is refused too. Both name the node.
#[test]
fn scenes_f32_cannot_resolve_are_refused_naming_the_node() {
    let out = out_path("unresolved.png");
    for (node, want) in [
        (r#"{"name":"speck","mesh":0,"scale":[1e-2,1e-2,1e-2],"translation":[100,100,100]}"#, "from the origin"),
        (r#"{"name":"speck","mesh":0,"scale":[1e-9,1e-9,1e-9]}"#, "1e-8"),
    ] {
        let scene = gltf_scene("unresolved", "tri.bin", node);
        let r = run(&render_args(&["--method", "none", "--scene", s(&scene)], &out));
        assert_refused(&r, &[s(&scene), "\"speck\"", want], &[]);
    }
}

/// A 3×16383 map took 138 s in the sector prefilter and rendered with a
/// stretch warning; it is refused by its header now, with a 2:1 size.
#[test]
fn env_far_from_two_to_one_is_refused() {
    let tall = write_env("tall.exr", 3, 16383, |_, y| 1.0 + y as f32 / 16383.0);
    let out = out_path("tall.npz");
    let r = run(&["prefilter", "--env", s(&tall), "--out", s(&out)]);
    assert_refused(&r, &[s(&tall), "3×16383", "lat-long map is 2:1", "314×157"], &[]);
}
