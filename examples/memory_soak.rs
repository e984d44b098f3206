//! Memory of one instance, and a long run that must keep it flat.
//!
//! ```text
//! cargo run --release --example memory_soak -- [SIMULATED_SECONDS (3600)] [STEP (0.001)]
//! ```
//! 1. Per instance: 50 instances with tau at the allocated maximum (1 s), each run 3 s at
//!    1 ms steps (the delay history is then full); the RSS growth divided by 50, the
//!    number of history points and the serialized state size of one.
//! 2. Soak: one instance (tau = 0.05 s: with a 1 s delay the posture is unstable and the
//!    body falls after ~3.7 s; the history kept is sized by the 1 s allocated maximum,
//!    not by tau, so it is the same length), SIMULATED_SECONDS at STEP with an input that changes
//!    at every communication point (M_p = 2 sin(pi t) N.m, so every step is a
//!    discontinuity the solver must restart at, the worst case for breakpoint and history
//!    bookkeeping). RSS (/proc/self/statm), history points and blob size every 5 %.
//!    Exit status 1 if the RSS of the last quarter exceeds that at 10 % by more than 1 MiB
//!    or the largest history of the second half exceeds that of the first by 20 %.
//!
//! Goes through the exported FMI functions of the rlib (the same code as the packed .so).

use reflex_stance::fmi2::ffi::*;
use reflex_stance::fmi2::host::stderr_error_callbacks;
use reflex_stance::fmi2::*;
use reflex_sim::variables::by_name;
use std::ffi::CString;
use std::ptr::null;
use std::time::Instant;

fn instance(name: &str, tau: f64) -> fmi2Component {
    // Errors only: recording every message of a one-hour run would itself grow memory.
    let functions = stderr_error_callbacks();
    let (name, guid) = (CString::new(name).unwrap(), CString::new(reflex_stance::fmi2::GUID).unwrap());
    unsafe {
        let c = fmi2Instantiate(name.as_ptr(), fmi2Type::fmi2CoSimulation, guid.as_ptr(), null(), &functions, 0, 0);
        assert!(!c.is_null());
        let vr = by_name("tau").unwrap().value_reference();
        assert_eq!(fmi2SetReal(c, &vr, 1, &tau), fmi2Status::fmi2OK);
        assert_eq!(fmi2SetupExperiment(c, 1, 1e-6, 0.0, 0, 0.0), fmi2Status::fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status::fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2Status::fmi2OK);
        c
    }
}

fn rss_bytes() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap();
    let pages: u64 = statm.split_whitespace().nth(1).unwrap().parse().unwrap();
    pages * 4096
}

/// (history points, serialized state bytes) of the instance now.
fn history_and_blob(c: fmi2Component) -> (usize, usize) {
    unsafe {
        let bytes = reflex_stance::fmi2::host::current_state_bytes(c).expect("a snapshot of a live instance");
        let data = reflex_stance::engine::state::decode_for::<reflex_stance::engine::InstanceData>(&bytes, reflex_stance::fmi2::GUID).unwrap();
        let json = serde_json::to_value(&data).unwrap();
        let points = json["simulation"]["solver"]["history"]["points"].as_array().map_or(0, Vec::len);
        (points, bytes.len())
    }
}

fn step(c: fmi2Component, m_p_vr: u32, t: f64, h: f64) {
    let m = 2.0 * (std::f64::consts::PI * t).sin();
    unsafe {
        assert_eq!(fmi2SetReal(c, &m_p_vr, 1, &m), fmi2Status::fmi2OK);
        let status = fmi2DoStep(c, t, h, 1);
        assert_eq!(status, fmi2Status::fmi2OK, "step at t = {t}");
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seconds: f64 = args.first().and_then(|s| s.parse().ok()).unwrap_or(3600.0);
    let h: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1e-3);
    let m_p = by_name("M_p").unwrap().value_reference();

    // 1. Per instance.
    let before = rss_bytes();
    let instances: Vec<fmi2Component> = (0..50).map(|k| instance(&format!("i{k}"), 1.0)).collect();
    for &c in &instances {
        for n in 0..3000 {
            step(c, m_p, n as f64 * 1e-3, 1e-3);
        }
    }
    let per_instance = (rss_bytes().saturating_sub(before)) / 50;
    let (points, blob) = history_and_blob(instances[0]);
    println!("per instance (tau = 1 s, 3 s at 1 ms): RSS {:.1} KiB, {points} history points, serialized state {blob} bytes", per_instance as f64 / 1024.0);
    for c in instances {
        unsafe { fmi2FreeInstance(c) };
    }

    // 2. Soak.
    let c = instance("soak", 0.05);
    let steps = (seconds / h).round() as u64;
    let report_every = (steps / 20).max(1);
    let start = Instant::now();
    let mut samples = Vec::new();
    println!("{:>10} {:>10} {:>10} {:>10} {:>8}", "t [s]", "RSS [KiB]", "history", "blob [B]", "wall [s]");
    for n in 0..steps {
        step(c, m_p, n as f64 * h, h);
        if (n + 1) % report_every == 0 {
            let (points, blob) = history_and_blob(c);
            let rss = rss_bytes();
            let t = (n + 1) as f64 * h;
            println!("{t:>10.0} {:>10} {points:>10} {blob:>10} {:>8.1}", rss / 1024, start.elapsed().as_secs_f64());
            samples.push((t, rss, points));
        }
    }
    unsafe { fmi2FreeInstance(c) };
    let at_10 = samples[samples.len() / 10].1;
    let late_max = samples[samples.len() * 3 / 4..].iter().map(|s| s.1).max().unwrap();
    // The history length fluctuates with the solver's step sizes (one point per accepted
    // step within the last 1 s); bounded means the second half never exceeds the first.
    let half = samples.len() / 2;
    let points_early = samples[..half].iter().map(|s| s.2).max().unwrap();
    let points_late = samples[half..].iter().map(|s| s.2).max().unwrap();
    let flat = late_max <= at_10 + 1024 * 1024 && points_late <= points_early + points_early / 5;
    println!(
        "soak {seconds} s at {h} s steps in {:.1} s wall: RSS at 10 % {} KiB, max in the last quarter {} KiB; largest history (points) first half {points_early}, second half {points_late}: {}",
        start.elapsed().as_secs_f64(),
        at_10 / 1024,
        late_max / 1024,
        if flat { "flat" } else { "GROWING" }
    );
    if !flat {
        std::process::exit(1);
    }
}
