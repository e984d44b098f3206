//! The packed FMU, loaded with dlopen through `reflex_cli::importer::LoadedFmu`
//! (the importer `reflex-stance pulse` uses), in 8 threads at once: every thread's run is
//! bit-identical to the same run done sequentially. The FMU is packed by the binary into a
//! temporary directory, so the test uses exactly what `reflex-stance pack` ships.
//!
//! (LoadedFmu unpacks each FMU into its own directory, so each thread has its own copy of
//! the library; many instances in *one* loaded library in parallel threads are checked by
//! the C driver of `tests/leaks/run.sh`, mode `threads`, and in-process by
//! `tests/fmi_calls.rs`.)

use reflex_cli::importer::LoadedFmu;
use std::path::{Path, PathBuf};
use std::process::Command;

fn packed_fmu() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("reflexstance-parallel-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fmu = dir.join("ReflexStance.fmu");
    let out = Command::new(env!("CARGO_BIN_EXE_reflex-stance")).args(["pack", "-o"]).arg(&fmu).output().expect("binary runs");
    assert!(out.status.success(), "pack failed: {}", String::from_utf8_lossy(&out.stderr));
    fmu
}

/// A 1 s run at 10 ms steps with a 10 N.m push on [0.1, 0.2) s: theta and F_sol as bits.
fn pulse(fmu: &Path, name: &str, kp: f64) -> Vec<u64> {
    let mut instance = LoadedFmu::open(fmu, name).unwrap();
    instance.set_real("kp", kp).unwrap();
    instance.initialize(0.0, Some(1e-6)).unwrap();
    let vrs = [instance.value_reference("theta").unwrap(), instance.value_reference("F_sol").unwrap()];
    let mut out = Vec::new();
    for k in 0..100 {
        let t = k as f64 * 0.01;
        instance.set_real("M_p", if (0.1..0.2).contains(&(t + 1e-12)) { 10.0 } else { 0.0 }).unwrap();
        assert_eq!(instance.do_step(t, 0.01).unwrap(), 0, "step at {t}");
        let mut values = [0.0; 2];
        instance.get_reals(&vrs, &mut values).unwrap();
        out.extend(values.map(f64::to_bits));
    }
    out
}

#[test]
fn eight_threads_on_the_packed_fmu_equal_the_sequential_runs() {
    let fmu = packed_fmu();
    let gains = [50.0, 50.0, 80.0, 80.0, 120.0, 120.0, 200.0, 200.0];
    let sequential: Vec<Vec<u64>> = gains.iter().enumerate().map(|(k, &kp)| pulse(&fmu, &format!("seq {k}"), kp)).collect();
    let parallel: Vec<Vec<u64>> = std::thread::scope(|scope| {
        let handles: Vec<_> = gains
            .iter()
            .enumerate()
            .map(|(k, &kp)| {
                let fmu = &fmu;
                scope.spawn(move || pulse(fmu, &format!("thread {k}"), kp))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (k, (a, b)) in sequential.iter().zip(&parallel).enumerate() {
        assert_eq!(a, b, "thread {k} (kp = {}) differs from its sequential run", gains[k]);
    }
    // Different gains give different runs: the comparison is not trivially true.
    assert_ne!(sequential[0], sequential[2]);
    let _ = std::fs::remove_dir_all(fmu.parent().unwrap());
}
