//! The fuzz harness: a seeded PRNG, a case runner that turns panics, giant
//! allocations and slow cases into findings, and a watchdog for hangs.
//!
//! Every case runs under `catch_unwind` with a quiet panic hook (the hook
//! records where the panic happened, so a panic in dirocc's own code is told
//! apart from one in a dependency that the loader's own net caught). The
//! global allocator records the largest single request of the case: a
//! header that makes a loader ask for gigabytes is a finding even when the
//! kernel would have granted the (lazily zeroed) memory.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Mutex, Once, OnceLock};
use std::time::{Duration, Instant};

/// The largest single allocation a case may request. The inputs are a few
/// kilobytes; a loader that sizes a buffer from a header field without
/// checking it against the file asks for far more than this.
pub const ALLOC_LIMIT: usize = 64 << 20;
/// A case slower than this is a finding (the valid seeds load in about a
/// millisecond; a loop driven by a header count is what takes seconds).
pub const SLOW: Duration = Duration::from_secs(2);
/// A case still running after this is a hang: the watchdog names the input
/// and aborts the process (a hang cannot be unwound).
const HANG: Duration = Duration::from_secs(30);

/// xorshift64*: small, fast, and the same stream on every machine.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in 0..n (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    pub fn chance(&mut self, one_in: usize) -> bool {
        self.below(one_in) == 0
    }
    pub fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// Values that break size arithmetic: zero, one, sign and width boundaries.
pub const INTERESTING_U32: [u32; 14] = [
    0,
    1,
    2,
    3,
    0x7f,
    0xff,
    0xffff,
    0x1_0000,
    0x7fff_fffe,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_fffe,
    0xffff_ffff,
    0x1000_0000,
];

// ---- allocation tracking ----

static PEAK_REQUEST: AtomicUsize = AtomicUsize::new(0);
/// Where the current input lies, for the message printed when the system
/// allocator itself refuses a request (the process then aborts).
static CURRENT_INPUT: OnceLock<Mutex<String>> = OnceLock::new();

pub struct Tracking;

impl Tracking {
    fn note(size: usize, result: *mut u8) -> *mut u8 {
        PEAK_REQUEST.fetch_max(size, Ordering::Relaxed);
        if result.is_null() {
            // About to abort in handle_alloc_error: say which input did it.
            // try_lock: never block (or re-enter) inside the allocator.
            if let Some(name) = CURRENT_INPUT.get().and_then(|m| m.try_lock().ok()) {
                use std::io::Write;
                let _ = writeln!(std::io::stderr(), "fuzz: allocation of {size} bytes failed; input: {}", *name);
            }
        }
        result
    }
}

// SAFETY: forwards every call to `System` unchanged; only records sizes.
unsafe impl GlobalAlloc for Tracking {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        Self::note(layout.size(), System.alloc(layout))
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        Self::note(layout.size(), System.alloc_zeroed(layout))
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        Self::note(new_size, System.realloc(ptr, layout, new_size))
    }
}

// ---- panics and hangs ----

thread_local! {
    static IN_CASE: Cell<bool> = const { Cell::new(false) };
}
/// The last panic raised inside a case: "message at file:line".
static LAST_PANIC: Mutex<Option<String>> = Mutex::new(None);
/// Milliseconds since `epoch()` at which the running case started; 0 = none.
static CASE_STARTED_MS: AtomicU64 = AtomicU64::new(0);

fn epoch() -> Instant {
    static EPOCH: OnceLock<Instant> = OnceLock::new();
    *EPOCH.get_or_init(Instant::now)
}

/// Installs the quiet panic hook (outside a case, panics print as usual so
/// that a failing assertion of the test itself is shown) and the watchdog.
pub fn install() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = epoch();
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if IN_CASE.with(Cell::get) {
                let at = info.location().map(|l| format!("{}:{}", l.file(), l.line())).unwrap_or_default();
                let text = payload_text(info.payload());
                *LAST_PANIC.lock().unwrap_or_else(|e| e.into_inner()) = Some(format!("{text} at {at}"));
            } else {
                default(info);
            }
        }));
        std::thread::spawn(watchdog);
    });
}

fn watchdog() {
    loop {
        std::thread::sleep(Duration::from_millis(500));
        let started = CASE_STARTED_MS.load(Ordering::Relaxed);
        let now = epoch().elapsed().as_millis() as u64;
        if started != 0 && now.saturating_sub(started) > HANG.as_millis() as u64 {
            let input = CURRENT_INPUT.get().map(|m| m.lock().unwrap_or_else(|e| e.into_inner()).clone());
            eprintln!("fuzz: a case ran over {HANG:?} (a hang); input left at {}", input.unwrap_or_default());
            std::process::abort();
        }
    }
}

fn payload_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "non-string panic".to_string())
}

/// What a loader did with one input.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    Loaded,
    Refused,
    /// Refused with "decoder panicked": a dependency panicked (where: the
    /// panic's file and line) and the loader's own `catch_unwind` turned
    /// it into an error.
    RefusedAfterDependencyPanic(String),
}

/// One case's outcome: a verdict, or why it is a finding.
pub type Outcome = Result<Verdict, String>;

/// Runs `load` on the input at `input` (already written there) and judges
/// it. `load` returns `Ok(())` when the input loaded (and passed the
/// format's invariants, which it checks with asserts) and the loader's
/// error text when it refused the input.
pub fn run_case(input: &Path, load: impl FnOnce() -> Result<(), String>) -> (Outcome, Duration) {
    let start = Instant::now();
    let outcome = judge_case(input, load);
    (outcome, start.elapsed())
}

fn judge_case(input: &Path, load: impl FnOnce() -> Result<(), String>) -> Outcome {
    *CURRENT_INPUT.get_or_init(|| Mutex::new(String::new())).lock().unwrap() = input.display().to_string();
    *LAST_PANIC.lock().unwrap() = None;
    PEAK_REQUEST.store(0, Ordering::Relaxed);
    IN_CASE.with(|c| c.set(true));
    let start = Instant::now();
    CASE_STARTED_MS.store(epoch().elapsed().as_millis().max(1) as u64, Ordering::Relaxed);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(load));
    CASE_STARTED_MS.store(0, Ordering::Relaxed);
    let elapsed = start.elapsed();
    IN_CASE.with(|c| c.set(false));
    let peak = PEAK_REQUEST.load(Ordering::Relaxed);
    let last_panic = LAST_PANIC.lock().unwrap().take();
    let verdict = match result {
        Err(_) => return Err(format!("panicked: {}", last_panic.unwrap_or_default())),
        Ok(Ok(())) => Verdict::Loaded,
        Ok(Err(e)) if e.contains("decoder panicked") => {
            // The net is for dependencies; a panic in dirocc's own code is
            // a bug even when the net caught it.
            let at = last_panic.unwrap_or_default();
            if at.contains(" at src/") {
                return Err(format!("dirocc code panicked (caught by the loader's net): {at}"));
            }
            Verdict::RefusedAfterDependencyPanic(at.rsplit(" at ").next().unwrap_or_default().to_string())
        }
        Ok(Err(_)) => Verdict::Refused,
    };
    if peak > ALLOC_LIMIT {
        return Err(format!("requested {peak} bytes in one allocation (limit {ALLOC_LIMIT})"));
    }
    if elapsed > SLOW {
        return Err(format!("took {elapsed:?}"));
    }
    Ok(verdict)
}

/// Counts per verdict and the findings of one fuzzing run.
#[derive(Default)]
pub struct Tally {
    pub iterations: usize,
    pub loaded: usize,
    pub refused: usize,
    pub dependency_panics: usize,
    /// Where the dependencies panicked, with counts.
    pub panic_sites: std::collections::BTreeMap<String, usize>,
    pub findings: Vec<String>,
    /// The slowest case: how long and which.
    pub slowest: (Duration, String),
}

impl Tally {
    pub fn add(&mut self, label: &str, (outcome, took): (Outcome, Duration), save: impl FnOnce() -> PathBuf) {
        self.iterations += 1;
        if took > self.slowest.0 {
            self.slowest = (took, label.to_string());
        }
        match outcome {
            Ok(Verdict::Loaded) => self.loaded += 1,
            Ok(Verdict::Refused) => self.refused += 1,
            Ok(Verdict::RefusedAfterDependencyPanic(at)) => {
                self.dependency_panics += 1;
                *self.panic_sites.entry(at).or_default() += 1;
            }
            Err(why) => self.findings.push(format!("{label}: {why} (input saved to {})", save().display())),
        }
    }

    pub fn report(&self, format: &str, elapsed: Duration) {
        println!(
            "fuzz {format}: {} iterations in {:.1} s: {} loaded, {} refused, {} refused after a dependency panic, \
             {} findings; slowest case {:.1} ms ({})",
            self.iterations,
            elapsed.as_secs_f64(),
            self.loaded,
            self.refused,
            self.dependency_panics,
            self.findings.len(),
            self.slowest.0.as_secs_f64() * 1e3,
            self.slowest.1
        );
        for (at, n) in &self.panic_sites {
            println!("    dependency panic at {at}: {n}x (caught by the loader's catch_unwind)");
        }
    }
}

/// How long or how many: `DIROCC_FUZZ_SECONDS` (split evenly over the
/// formats) runs by the clock, otherwise the fixed CI iteration count.
pub enum Budget {
    Iterations(usize),
    Until(Instant),
}

impl Budget {
    pub fn for_format(ci_iterations: usize, formats: u32) -> Budget {
        match std::env::var("DIROCC_FUZZ_SECONDS").ok().and_then(|s| s.parse::<f64>().ok()) {
            Some(s) => Budget::Until(Instant::now() + Duration::from_secs_f64(s.max(0.0) / formats as f64)),
            None => Budget::Iterations(ci_iterations),
        }
    }
    pub fn more(&self, done: usize) -> bool {
        match self {
            Budget::Iterations(n) => done < *n,
            Budget::Until(t) => Instant::now() < *t,
        }
    }
}

/// The seed: `DIROCC_FUZZ_SEED` or a fixed one, so CI runs the same cases.
pub fn seed(format_salt: u64) -> u64 {
    let base = std::env::var("DIROCC_FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(13);
    base ^ format_salt
}

/// A scratch folder per format and process, in memory where there is a
/// tmpfs (each case writes its input: a disk would dominate the time).
pub fn scratch(format: &str) -> PathBuf {
    let shm = Path::new("/dev/shm");
    let base = if shm.is_dir() { shm.to_path_buf() } else { std::env::temp_dir() };
    let dir = base.join(format!("dirocc-fuzz-{}-{format}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Where a finding's input is kept for replay (and for the corpus).
pub fn findings_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-findings");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Byte-level mutations: what a truncated download, a bad disk or a
/// hand-edited header does to a file.
pub fn mutate_bytes(rng: &mut Rng, bytes: &mut Vec<u8>) {
    let len = bytes.len();
    match rng.below(8) {
        0 if len > 0 => bytes.truncate(rng.below(len)),
        1 if len > 0 => {
            let at = rng.below(len);
            bytes[at] ^= 1 << rng.below(8);
        }
        2 if len > 0 => {
            let at = rng.below(len);
            bytes[at] = *rng.pick(&[0u8, 0xff, 0x7f, 0x80, 1]);
        }
        3 if len >= 4 => {
            let at = rng.below(len - 3);
            bytes[at..at + 4].copy_from_slice(&rng.pick(&INTERESTING_U32).to_le_bytes());
        }
        4 if len >= 8 => {
            let at = rng.below(len - 7);
            let v = *rng.pick(&[0u64, u64::MAX, 1 << 62, i64::MAX as u64, len as u64, len as u64 - 1]);
            bytes[at..at + 8].copy_from_slice(&v.to_le_bytes());
        }
        5 => {
            let at = rng.below(len + 1);
            let n = 1 + rng.below(16);
            let fill: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
            bytes.splice(at..at, fill);
        }
        6 if len > 0 => {
            let at = rng.below(len);
            let end = (at + 1 + rng.below(32)).min(len);
            bytes.drain(at..end);
        }
        _ if len > 0 => {
            // Duplicate a range: repeated headers and chunks.
            let at = rng.below(len);
            let end = (at + 1 + rng.below(64)).min(len);
            let copy = bytes[at..end].to_vec();
            let to = rng.below(len + 1);
            bytes.splice(to..to, copy);
        }
        _ => bytes.push(rng.next() as u8),
    }
}

/// The prefixes a truncation sweep keeps: every length up to 64 bytes
/// (headers), then about `steps` lengths spread over the rest.
pub fn truncation_lengths(len: usize, steps: usize) -> Vec<usize> {
    let mut out: Vec<usize> = (0..len.min(64)).collect();
    if len > 64 {
        let step = ((len - 64) / steps.max(1)).max(1);
        out.extend((64..len).step_by(step));
    }
    out
}
