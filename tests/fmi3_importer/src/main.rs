//! ReflexStance's FMI 3.0 FMU through an importer written by others: the Rust `fmi` crate
//! (rust-fmi 0.8: its own modelDescription parser, its own loading of
//! `binaries/x86_64-linux/ReflexStance.so`, its own fmi3 bindings generated from the
//! official headers).
//!
//! ```text
//! cargo run --release --manifest-path tests/fmi3_importer/Cargo.toml -- FMU REFERENCE_CSV
//! ```
//! Checks, exiting non-zero on the first failure:
//! 1. the model description as the crate reads it: FMI 3.0, Co-Simulation, the variables
//!    theta, M_p, kp, kv found by name, every one a Float64;
//! 2. the reference push (kp = 50 1/m, kv = 10 s/m, 10 N.m on [1.0, 1.1) s, 1 ms steps, 10 s)
//!    against the jitcdde reference CSV: every column within 1e-3 of its motion, as the
//!    fmpy tests require;
//! 3. fmi3GetOutputDerivatives(theta, order 1) against the central difference of the run;
//! 4. the fall (kp = 0): with earlyReturnAllowed the step ends early at the fall
//!    (earlyReturn and terminateSimulation true, lastSuccessfulTime inside the step,
//!    abs(theta) = theta_fall there);
//! 5. two instances side by side, stepping in turn, give the same numbers as one alone.

use fmi::fmi3::{import::Fmi3Import, CoSimulation, Common, Fmi3Model, GetSet};
use fmi::fmi3::schema::{AbstractVariableTrait, Variable};
use fmi::traits::FmiImport;
use std::collections::HashMap;
use std::process::ExitCode;

const H: f64 = 1e-3;

fn fail(message: String) -> ExitCode {
    eprintln!("fmi3 importer check FAILED: {message}");
    ExitCode::FAILURE
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let [_, fmu, reference] = &args[..] else { return fail("usage: fmi3-importer-check FMU REFERENCE_CSV".into()) };
    match run(fmu, reference) {
        Ok(lines) => {
            for line in lines {
                println!("{line}");
            }
            ExitCode::SUCCESS
        }
        Err(message) => fail(message),
    }
}

fn run(fmu: &str, reference: &str) -> Result<Vec<String>, String> {
    let mut report = Vec::new();
    let import: Fmi3Import = fmi::import::from_path(fmu).map_err(|e| format!("import {fmu}: {e}"))?;
    let md = import.model_description();
    if md.fmi_version != "3.0" || md.co_simulation.is_none() {
        return Err(format!("fmiVersion {} / CoSimulation {}", md.fmi_version, md.co_simulation.is_some()));
    }
    let mut vrs = HashMap::new();
    for variable in &md.model_variables.variables {
        let Variable::Float64(v) = variable else { return Err(format!("a variable that is not Float64: {variable:?}")) };
        vrs.insert(v.name().to_string(), v.value_reference());
    }
    let vr = |name: &str| vrs.get(name).copied().ok_or(format!("no variable {name}"));
    let (theta, omega, m_p, kp, kv, theta_fall) = (vr("theta")?, vr("omega")?, vr("M_p")?, vr("kp")?, vr("kv")?, vr("theta_fall")?);
    report.push(format!("model description: {} Float64 variables, token {}", vrs.len(), md.instantiation_token));

    // 2. the reference push, read every 1 ms
    let push = |t: f64| if (1.0..1.1 - 1e-12).contains(&t) { 10.0 } else { 0.0 };
    let mut cs = import.instantiate_cs("push", false, false, false, false, &[]).map_err(|e| format!("instantiate: {e}"))?;
    cs.enter_initialization_mode(None, 0.0, None).map_err(|e| format!("enter init: {e:?}"))?;
    cs.set_float64(&[kp, kv], &[50.0, 10.0]).map_err(|e| format!("set gains: {e:?}"))?;
    cs.exit_initialization_mode().map_err(|e| format!("exit init: {e:?}"))?;
    let mut rows = vec![[0.0, 0.0]];
    let mut derivative_check = None;
    for k in 0..10_000 {
        let t = k as f64 * H;
        cs.set_float64(&[m_p], &[push(t)]).map_err(|e| format!("set M_p at {t}: {e:?}"))?;
        let (mut event, mut terminate, mut early, mut last) = (false, false, false, 0.0);
        cs.do_step(t, H, true, &mut event, &mut terminate, &mut early, &mut last).map_err(|e| format!("do_step at {t}: {e:?}"))?;
        if event || terminate || early {
            return Err(format!("at t = {t}: event {event}, terminate {terminate}, early {early}"));
        }
        let mut values = [0.0; 2];
        cs.get_float64(&[theta, omega], &mut values).map_err(|e| format!("get at {t}: {e:?}"))?;
        rows.push(values);
        if k == 1500 {
            let mut d = [0.0];
            cs.get_output_derivatives(&[theta], &[1], &mut d).map_err(|e| format!("output derivatives: {e:?}"))?;
            derivative_check = Some((k + 1, d[0], values[1]));
        }
    }
    cs.terminate().map_err(|e| format!("terminate: {e:?}"))?;
    let text = std::fs::read_to_string(reference).map_err(|e| format!("{reference}: {e}"))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or("empty reference")?.split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).ok_or(format!("no column {name}"));
    let (ct, cth, com) = (column("time")?, column("theta")?, column("omega")?);
    let mut worst = [0.0f64; 2];
    let mut scale = [0.0f64; 2];
    let mut n = 0;
    for line in lines {
        let fields: Vec<f64> = line.split(',').map(|f| f.parse().unwrap_or(f64::NAN)).collect();
        let k = (fields[ct] / H).round() as usize;
        if k >= rows.len() || (k as f64 * H - fields[ct]).abs() > 1e-9 {
            return Err(format!("reference time {} not on the 1 ms grid", fields[ct]));
        }
        for (j, c) in [cth, com].into_iter().enumerate() {
            worst[j] = worst[j].max((rows[k][j] - fields[c]).abs());
            scale[j] = scale[j].max(fields[c].abs());
        }
        n += 1;
    }
    for (j, name) in ["theta", "omega"].into_iter().enumerate() {
        if !(worst[j] < 1e-3 * scale[j]) {
            return Err(format!("{name}: error {:.3e} vs motion {:.3e}", worst[j], scale[j]));
        }
        report.push(format!("reference push, {name}: max error {:.2e} of motion {:.2e} over {n} points", worst[j], scale[j]));
    }

    // 3. the output derivative against the run's central difference (theta at k+1 +- 1 ms)
    let (k, d, omega_k) = derivative_check.ok_or("no derivative taken")?;
    let central = (rows[k + 1][0] - rows[k - 1][0]) / (2.0 * H);
    if !((d - central).abs() < 1e-3 * central.abs().max(1e-9) && (d - omega_k).abs() <= 1e-12 * omega_k.abs().max(1e-12)) {
        return Err(format!("d theta/dt = {d}, central difference {central}, omega {omega_k}"));
    }
    report.push(format!("output derivative of theta at t = {} s: {d:.6e} rad/s (central difference {central:.6e}, omega {omega_k:.6e})", k as f64 * H));

    // 4. the fall, with early return
    let mut fall = import.instantiate_cs("fall", false, false, false, true, &[]).map_err(|e| format!("instantiate: {e}"))?;
    fall.enter_initialization_mode(None, 0.0, None).map_err(|e| format!("enter init: {e:?}"))?;
    fall.set_float64(&[kp], &[0.0]).map_err(|e| format!("set kp: {e:?}"))?;
    fall.exit_initialization_mode().map_err(|e| format!("exit init: {e:?}"))?;
    let (mut t, mut fell) = (0.0, None);
    for k in 0..30_000 {
        fall.set_float64(&[m_p], &[push(k as f64 * H)]).map_err(|e| format!("set M_p: {e:?}"))?;
        let (mut event, mut terminate, mut early, mut last) = (false, false, false, 0.0);
        fall.do_step(t, H, true, &mut event, &mut terminate, &mut early, &mut last).map_err(|e| format!("do_step: {e:?}"))?;
        if terminate {
            if !(early && !event && last > t && last < t + H) {
                return Err(format!("the fall: early {early}, event {event}, lastSuccessfulTime {last} for the step [{t}, {}]", t + H));
            }
            fell = Some(last);
            break;
        }
        t = last;
    }
    let at = fell.ok_or("kp = 0: the body did not fall in 30 s")?;
    let mut values = [0.0; 2];
    fall.get_float64(&[theta, theta_fall], &mut values).map_err(|e| format!("get: {e:?}"))?;
    if !((values[0].abs() - values[1]).abs() < 1e-6 * values[1]) {
        return Err(format!("at the fall theta = {}, theta_fall = {}", values[0], values[1]));
    }
    fall.terminate().map_err(|e| format!("terminate: {e:?}"))?;
    report.push(format!("the fall: early return at t = {at} s, theta = {} rad", values[0]));

    // 5. two instances in turn: the same numbers as the single run above
    let mut pair = [
        import.instantiate_cs("a", false, false, false, false, &[]).map_err(|e| format!("instantiate a: {e}"))?,
        import.instantiate_cs("b", false, false, false, false, &[]).map_err(|e| format!("instantiate b: {e}"))?,
    ];
    for i in pair.iter_mut() {
        i.enter_initialization_mode(None, 0.0, None).map_err(|e| format!("{e:?}"))?;
        i.set_float64(&[kp, kv], &[50.0, 10.0]).map_err(|e| format!("{e:?}"))?;
        i.exit_initialization_mode().map_err(|e| format!("{e:?}"))?;
    }
    for k in 0..2000 {
        let t = k as f64 * H;
        for i in pair.iter_mut() {
            i.set_float64(&[m_p], &[push(t)]).map_err(|e| format!("{e:?}"))?;
            let (mut a, mut b, mut c, mut d) = (false, false, false, 0.0);
            i.do_step(t, H, true, &mut a, &mut b, &mut c, &mut d).map_err(|e| format!("{e:?}"))?;
            let mut v = [0.0];
            i.get_float64(&[theta], &mut v).map_err(|e| format!("{e:?}"))?;
            if v[0].to_bits() != rows[k + 1][0].to_bits() {
                return Err(format!("two instances: theta {} at t = {} s, one instance {}", v[0], t + H, rows[k + 1][0]));
            }
        }
    }
    report.push("two instances stepping in turn: bit-identical to one alone over 2 s".into());
    Ok(report)
}
