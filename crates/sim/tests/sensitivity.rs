//! The sensitivities of a recorded run (reflex_sim::sensitivity) against central
//! differences of whole runs, for each parameter, at a set beyond the paper's defaults
//! (kf != 0, a longer delay), under a held, switching input; and bad recordings refused.

use reflex_model::{Inputs, Params};
use reflex_sim::sensitivity::{simulate_recording, HeldInputs, RecordingError, Sensitive};

fn input(duration: f64, h: f64) -> HeldInputs {
    let n = (duration / h).round() as usize + 1;
    let times: Vec<f64> = (0..n).map(|k| k as f64 * h).collect();
    // A +-3 N.m square wave of irregular lengths.
    let inputs = times
        .iter()
        .map(|&t| Inputs { m_p: if ((t * 3.7).floor() as i64 + (t * 1.3).floor() as i64) % 2 == 0 { 3.0 } else { -3.0 }, ..Inputs::default() })
        .collect();
    HeldInputs { times, inputs }
}

fn params() -> Params {
    Params { u: 0.12, kp: 55.0, kv: 14.0, kf: -5e-5, tau: 0.11, ..Params::default() }
}

#[test]
fn sensitivities_equal_central_differences() {
    let input = input(6.0, 0.01);
    let base = params();
    let run = simulate_recording(&base, &input, &Sensitive::ALL, 1e-10, 3e-3).unwrap();
    for (j, which) in Sensitive::ALL.iter().enumerate() {
        let field: fn(&mut Params) -> &mut f64 = match which {
            Sensitive::U => |p| &mut p.u,
            Sensitive::Kp => |p| &mut p.kp,
            Sensitive::Kv => |p| &mut p.kv,
            Sensitive::Kf => |p| &mut p.kf,
            Sensitive::Tau => |p| &mut p.tau,
        };
        let mut value = base.clone();
        let h = 1e-5 * field(&mut value).abs();
        let shifted = |sign: f64| {
            let mut p = base.clone();
            *field(&mut p) += sign * h;
            simulate_recording(&p, &input, &[], 1e-11, 3e-3).unwrap()
        };
        let (plus, minus) = (shifted(1.0), shifted(-1.0));
        for state in [0, 2, 4, 5] {
            let exact: Vec<f64> = (0..input.times.len()).map(|k| run.sensitivities[(k * 5 + j) * 6 + state]).collect();
            let scale = exact.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            let worst = (0..input.times.len())
                .map(|k| ((plus.states[k][state] - minus.states[k][state]) / (2.0 * h) - exact[k]).abs())
                .fold(0.0, f64::max);
            assert!(worst <= 1e-5 * scale, "{which:?}, state {state}: {worst:e} against {scale:e}");
        }
    }
}

#[test]
fn bad_recordings_are_refused_with_the_reason() {
    let mut input = input(1.0, 0.01);
    input.times[5] = input.times[4];
    let err = simulate_recording(&params(), &input, &[], 1e-8, 1e-3).unwrap_err();
    assert!(matches!(&err, RecordingError::BadRecording(m) if m.contains("not strictly increasing at row 5")), "{err}");
    let mut input = self::input(1.0, 0.01);
    input.inputs[3].m_p = f64::NAN;
    let err = simulate_recording(&params(), &input, &[], 1e-8, 1e-3).unwrap_err();
    assert!(err.to_string().contains("M_p = NaN at row 3"), "{err}");
    let err = simulate_recording(&params(), &self::input(1.0, 0.01), &[Sensitive::Kp, Sensitive::Kp], 1e-8, 1e-3).unwrap_err();
    assert!(err.to_string().contains("kp asked for twice"), "{err}");
    let bad = Params { u: 2.0, ..params() };
    assert!(simulate_recording(&bad, &self::input(1.0, 0.01), &[], 1e-8, 1e-3).unwrap_err().to_string().contains("u = 2"));
}
