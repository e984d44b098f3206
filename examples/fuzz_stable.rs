//! A fuzz driver for the stable toolchain: the properties of `fuzz/src/checks.rs` (the
//! same ones the cargo-fuzz/libFuzzer targets check) on random mutations of seed inputs,
//! for a bounded time. No coverage feedback (that needs libFuzzer's instrumentation and a
//! nightly compiler, which a fresh CI machine does not have): it is the short run CI can
//! afford; `fuzz/run.sh` uses libFuzzer where a nightly toolchain exists.
//!
//! ```text
//! cargo run --release --example fuzz_stable -- [TARGET|all] [SECONDS] [--seeds DIR]
//! ```
//! Seeds: built-in ones (real serialized states, valid instantiate inputs, XML specials)
//! plus the files in `fuzz/corpus/TARGET/` and `fuzz/regressions/TARGET/`. A failing input
//! is written to `fuzz/artifacts/TARGET/` and the exit status is 1. `--seeds DIR` writes
//! the built-in seeds to `DIR/TARGET/` (the start corpus for libFuzzer) and exits;
//! `--replay TARGET FILE` runs one input.

#[path = "../fuzz/src/checks.rs"]
mod checks;

use reflex_stance::fmi2::ffi::*;
use reflex_stance::fmi2::*;
use std::path::{Path, PathBuf};
use std::ptr::null;
use std::sync::Mutex;
use std::time::{Duration, Instant};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// xorshift64*: reproducible, dependency-free.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 { 0 } else { (self.next() % n as u64) as usize }
    }
}

/// Serialized states of a few real instances: just instantiated, initialized, mid-run.
fn real_blobs() -> Vec<Vec<u8>> {
    let log = reflex_stance::fmi2::host::RecordingLog::default();
    let functions = log.callbacks();
    let guid = std::ffi::CString::new(reflex_stance::fmi2::GUID).unwrap();
    let mut blobs = Vec::new();
    unsafe {
        let c = fmi2Instantiate(c"seed".as_ptr(), fmi2Type::fmi2CoSimulation, guid.as_ptr(), null(), &functions, 0, 0);
        let mut snapshot = |c| blobs.push(reflex_stance::fmi2::host::current_state_bytes(c).expect("a snapshot of a live instance"));
        snapshot(c);
        fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0);
        fmi2EnterInitializationMode(c);
        fmi2ExitInitializationMode(c);
        snapshot(c);
        let m_p = reflex_sim::variables::by_name("M_p").unwrap().value_reference();
        fmi2SetReal(c, &m_p, 1, &10.0);
        for n in 0..20 {
            fmi2DoStep(c, n as f64 * 0.01, 0.01, 0);
        }
        snapshot(c);
        fmi2FreeInstance(c);
    }
    blobs
}

/// Serialized FMI 3 states: just instantiated, initialized, mid-run, after the fall.
fn real_blobs3() -> Vec<Vec<u8>> {
    use reflex_stance::fmi3::ffi::*;
    use reflex_stance::fmi3::*;
    let log = checks::Log3::default();
    let c = checks::instance3(&log, "seed3");
    let mut blobs = Vec::new();
    unsafe {
        let mut snapshot = |c| {
            let mut s: fmi3FMUState = std::ptr::null_mut();
            fmi3GetFMUState(c, &mut s);
            let mut size = 0;
            fmi3SerializedFMUStateSize(c, s, &mut size);
            let mut bytes = vec![0u8; size];
            fmi3SerializeFMUState(c, s, bytes.as_mut_ptr(), size);
            fmi3FreeFMUState(c, &mut s);
            blobs.push(bytes);
        };
        snapshot(c);
        let vr = |n| reflex_sim::variables::by_name(n).unwrap().value_reference();
        fmi3SetFloat64(c, [vr("kp"), vr("u")].as_ptr(), 2, [0.0, 0.01].as_ptr(), 2);
        fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0);
        fmi3ExitInitializationMode(c);
        snapshot(c);
        fmi3SetFloat64(c, &vr("M_p"), 1, &10.0, 1);
        let (mut e, mut t, mut r, mut last) = (false, false, false, 0.0);
        for n in 0..20 {
            fmi3DoStep(c, n as f64 * 0.01, 0.01, false, &mut e, &mut t, &mut r, &mut last);
        }
        snapshot(c);
        let mut n = 20;
        while !t && n < 1000 {
            fmi3DoStep(c, last, 0.01, false, &mut e, &mut t, &mut r, &mut last);
            n += 1;
        }
        snapshot(c);
        fmi3FreeInstance(c);
    }
    blobs
}

fn builtin_seeds(target: &str) -> Vec<Vec<u8>> {
    match target {
        "deserialize_state3" => {
            let header = 12 + reflex_stance::fmi3::TOKEN.len() + 8;
            real_blobs3()
                .into_iter()
                .flat_map(|blob| {
                    let payload = blob[header..blob.len() - 4].to_vec();
                    [[&[1u8][..], &blob].concat(), [&[0u8][..], &payload].concat()]
                })
                .collect()
        }
        "deserialize_state" => {
            let header = 12 + reflex_stance::fmi2::GUID.len() + 8;
            real_blobs()
                .into_iter()
                .flat_map(|blob| {
                    let payload = blob[header..blob.len() - 4].to_vec();
                    [[&[1u8][..], &blob].concat(), [&[0u8][..], &payload].concat()]
                })
                .collect()
        }
        "instantiate_and_set" => {
            let pair = |name: &str, value: f64| {
                let vr = reflex_sim::variables::by_name(name).unwrap().value_reference();
                [vr.to_le_bytes().to_vec(), value.to_le_bytes().to_vec()].concat()
            };
            let strings = |name: &[u8], guid: &[u8], resource: &[u8]| {
                let mut out = Vec::new();
                for s in [name, guid, resource] {
                    out.push(s.len() as u8);
                    out.extend_from_slice(s);
                }
                out
            };
            vec![
                [vec![1 | 8], strings(b"inst", b"", b"file:///tmp/res"), pair("kp", 80.0), pair("M_p", 5.0)].concat(),
                [vec![1 | 8 | 16], strings(b"inst%s", b"", b"file:/tmp/a%20b"), pair("tau", 0.2), pair("kv", -1e3), pair("kp", 1e6)].concat(),
                [vec![8], strings(b"x", reflex_stance::fmi2::GUID.as_bytes(), b""), pair("u", 0.5)].concat(),
                [vec![1 | 8], strings(b"n", b"", b"file://localhost/x"), pair("kf", 1e-2), pair("theta_0", 0.4), pair("M_p", 1e4)].concat(),
            ]
        }
        _ => vec![
            b"plain".to_vec(),
            b"a < b & c > \"d\" 'e'".to_vec(),
            b"tab\there\nnewline\rreturn".to_vec(),
            "\u{1}\u{0}\u{FFFE}\u{FFFF} \u{10FFFF} \u{e9}".as_bytes().to_vec(),
            vec![0xff, 0xfe, b'&', b'#', b'x', b'1', b';'],
        ],
    }
}

fn files_in(dir: &Path) -> Vec<Vec<u8>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir).into_iter().flatten().flatten().map(|e| e.path()).collect();
    paths.sort();
    paths.into_iter().filter(|p| p.is_file()).filter_map(|p| std::fs::read(p).ok()).collect()
}

fn mutate(rng: &mut Rng, input: &mut Vec<u8>, pool: &[Vec<u8>]) {
    const SPECIAL: [u8; 8] = [0x00, 0xff, 0x7f, 0x80, 0x01, b'%', b'&', b'<'];
    for _ in 0..1 + rng.below(4) {
        let len = input.len();
        match rng.below(8) {
            0 if len > 0 => {
                let bit = rng.below(len * 8);
                input[bit / 8] ^= 1 << (bit % 8);
            }
            1 if len > 0 => {
                let at = rng.below(len);
                input[at] = SPECIAL[rng.below(SPECIAL.len())];
            }
            2 if len > 0 => {
                let at = rng.below(len);
                input[at] = rng.next() as u8;
            }
            3 => {
                let at = rng.below(len + 1);
                input.insert(at, rng.next() as u8);
            }
            4 if len > 0 => {
                let at = rng.below(len);
                let n = 1 + rng.below((len - at).min(16));
                input.drain(at..at + n);
            }
            5 if len > 0 => input.truncate(rng.below(len)),
            6 => {
                // Splice in a piece of another input.
                let other = &pool[rng.below(pool.len())];
                if !other.is_empty() {
                    let from = rng.below(other.len());
                    let n = 1 + rng.below(other.len() - from);
                    let at = rng.below(len + 1);
                    input.splice(at..at, other[from..from + n].iter().copied());
                }
            }
            _ if len >= 8 => {
                // An interesting 8-byte value (an f64 or u64 field) at a random place.
                let values = [f64::NAN.to_bits(), f64::INFINITY.to_bits(), (-0.0f64).to_bits(), 1e308f64.to_bits(), u64::MAX, 0, 1];
                let at = rng.below(len - 7);
                input[at..at + 8].copy_from_slice(&values[rng.below(values.len())].to_le_bytes());
            }
            _ => input.push(rng.next() as u8),
        }
    }
}

/// The input being run and since when, for the watchdog.
static CURRENT: Mutex<Option<(&'static str, Instant, Vec<u8>)>> = Mutex::new(None);

/// One input may take at most this long (libFuzzer's -timeout, for the same purpose: a
/// call that does not return is a finding, never an endless step).
const INPUT_TIMEOUT: Duration = Duration::from_secs(30);

fn watchdog() {
    std::thread::spawn(|| loop {
        std::thread::sleep(Duration::from_millis(200));
        let current = CURRENT.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((target, since, input)) = current.as_ref() {
            if since.elapsed() > INPUT_TIMEOUT {
                let path = save(target, "timeout", input);
                eprintln!("{target}: an input ran longer than {INPUT_TIMEOUT:?}; written to {path}");
                std::process::exit(2);
            }
        }
    });
}

fn save(target: &str, kind: &str, input: &[u8]) -> String {
    let dir = Path::new(ROOT).join("fuzz/artifacts").join(target);
    let _ = std::fs::create_dir_all(&dir);
    let hash = input.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3));
    let name = format!("{kind}-{hash:016x}");
    let _ = std::fs::write(dir.join(&name), input);
    format!("fuzz/artifacts/{target}/{name}")
}

/// Fuzzes one target for `budget`; returns (executions, failures).
fn fuzz(target: &'static str, check: fn(&[u8]), budget: Duration, seed: u64) -> (u64, u64) {
    let mut pool = builtin_seeds(target);
    pool.extend(files_in(&Path::new(ROOT).join("fuzz/corpus").join(target)));
    pool.extend(files_in(&Path::new(ROOT).join("fuzz/regressions").join(target)));
    let mut rng = Rng(seed | 1);
    let (mut executions, mut failures) = (0u64, 0u64);
    let start = Instant::now();
    while start.elapsed() < budget {
        let mut input = pool[rng.below(pool.len())].clone();
        if executions >= pool.len() as u64 {
            mutate(&mut rng, &mut input, &pool);
        }
        executions += 1;
        *CURRENT.lock().unwrap() = Some((target, Instant::now(), input.clone()));
        let outcome = std::panic::catch_unwind(|| check(&input));
        *CURRENT.lock().unwrap() = None;
        if outcome.is_err() {
            failures += 1;
            eprintln!("{target}: failing input written to {}", save(target, "crash", &input));
            if failures >= 5 {
                break;
            }
        }
    }
    (executions, failures)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(at) = args.iter().position(|a| a == "--seeds") {
        let dir = PathBuf::from(args.get(at + 1).expect("--seeds DIR"));
        for (target, _) in checks::TARGETS {
            let target_dir = dir.join(target);
            std::fs::create_dir_all(&target_dir).expect("seed directory");
            for (k, seed) in builtin_seeds(target).iter().enumerate() {
                std::fs::write(target_dir.join(format!("seed-{k}")), seed).expect("seed file");
            }
        }
        return;
    }
    if let Some(at) = args.iter().position(|a| a == "--replay") {
        // --replay TARGET FILE: run one input (to debug a finding).
        let (target, file) = (&args[at + 1], &args[at + 2]);
        let check = checks::TARGETS.iter().find(|(name, _)| name == target).expect("a target name").1;
        let start = Instant::now();
        check(&std::fs::read(file).expect("input file"));
        println!("{target} {file}: passed in {:?}", start.elapsed());
        return;
    }
    let which = args.first().map(String::as_str).unwrap_or("all");
    let seconds: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(20.0);
    let seed = std::env::var("FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(0x5eed_1234_u64);
    // The properties panic to report (the FMU's own guard catches its panics and logs
    // them, which the checks turn into a failure): print the message, not a backtrace.
    std::panic::set_hook(Box::new(|info| eprintln!("property violated: {info}")));
    watchdog();
    let mut total_failures = 0;
    for (target, check) in checks::TARGETS {
        if which != "all" && which != target {
            continue;
        }
        let start = Instant::now();
        let (executions, failures) = fuzz(target, check, Duration::from_secs_f64(seconds), seed);
        let elapsed = start.elapsed().as_secs_f64();
        println!("{target}: {executions} executions in {elapsed:.1} s ({:.0}/s), {failures} failing inputs", executions as f64 / elapsed);
        total_failures += failures;
    }
    if total_failures > 0 {
        std::process::exit(1);
    }
}
