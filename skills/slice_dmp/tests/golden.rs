//! The paper's DMP against the golden reference (part B of `dmp_golden.json`, copied into fixtures):
//! demonstrations `y = 0.10 − (0.03 + 0.02h)·mj(s) + 0.005h·sin(2πs)` at heights h ∈ {0.5, 1.0, 1.5},
//! features φ = [1, h], 19 Gaussians + ψ0, forward differences, Euler phase, closed-form ridge.

use serde_json::Value;
use sous_slice_dmp::basis::Basis;
use sous_slice_dmp::dmp::{AxisDmp, Dynamics};
use sous_slice_dmp::fit::{AxisDemo, AxisFit, Scheme, fit_axis, rmse};
use sous_slice_dmp::min_jerk;
use sous_slice_dmp::rollout::rollout_axis;

const FIXTURE: &str = include_str!("fixtures/dmp_golden_partB.json");

fn golden() -> Value {
    let v: Value = serde_json::from_str(FIXTURE).expect("fixture is JSON");
    v["partB_kroemer_style"].clone()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

const N: usize = 101;
const DT: f64 = 0.01;
const TAU: f64 = 0.5;

fn demo(h: f64) -> (Vec<f64>, Vec<f64>) {
    let t: Vec<f64> = (0..N).map(|k| k as f64 * DT).collect();
    let t_end = t[N - 1];
    let y = t
        .iter()
        .map(|&ti| {
            let s = ti / t_end;
            0.10 - (0.03 + 0.02 * h) * min_jerk(s)
                + 0.005 * h * (2.0 * std::f64::consts::PI * s).sin()
        })
        .collect();
    (t, y)
}

fn dynamics() -> Dynamics {
    Dynamics {
        alpha: 25.0,
        beta: 6.25,
        tau: TAU,
    }
}

fn fit(lambda: f64) -> AxisDmp {
    let basis = Basis::kroemer(19).expect("basis");
    let heights = [0.5, 1.0, 1.5];
    let data: Vec<_> = heights.iter().map(|&h| demo(h)).collect();
    let phis: Vec<[f64; 2]> = heights.iter().map(|&h| [1.0, h]).collect();
    let demos: Vec<AxisDemo<'_>> = data
        .iter()
        .zip(&phis)
        .map(|((t, y), phi)| AxisDemo {
            t,
            y,
            phi,
            tau: TAU,
        })
        .collect();
    let settings = AxisFit {
        alpha: 25.0,
        beta: 6.25,
        lambda,
        scheme: Scheme::Forward,
    };
    fit_axis(&demos, &basis, &settings).expect("fit")
}

#[test]
fn basis_matches_golden_centres_and_widths() {
    let g = golden();
    let basis = Basis::kroemer(19).expect("basis");
    for (a, b) in basis.centers.iter().zip(floats(&g["params"]["centers"])) {
        assert!((a - b).abs() < 1e-15, "centre {a} vs {b}");
    }
    for (a, b) in basis.widths.iter().zip(floats(&g["params"]["h"])) {
        assert!((a - b).abs() < 1e-9 * b, "width {a} vs {b}");
    }
}

#[test]
fn ridge_fit_reproduces_golden_weights_rollout_and_rmse() {
    let g = golden();
    let basis = Basis::kroemer(19).expect("basis");
    for (key, lambda) in [
        ("ridge_lambda_1e-06", 1e-6),
        ("ridge_lambda_0.001", 1e-3),
        ("ridge_lambda_1", 1.0),
    ] {
        let expected = &g[key];
        let axis = fit(lambda);
        let w: Vec<f64> = axis.weights.concat();
        let w_gold = floats(&expected["weights"]);
        assert_eq!(w.len(), w_gold.len());
        // Weights are about 0.04; at λ = 1e−6 the normal equations are ill-conditioned enough that the
        // summation order of XᵀX moves them by ~4e−10 (numpy/LAPACK vs this crate), with no effect on
        // the rollout.
        let worst = w
            .iter()
            .zip(&w_gold)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(worst < 1e-8, "{key}: weights differ by {worst:e}");

        let (_, y_true) = demo(1.25);
        let y = rollout_axis(&axis, &basis, &dynamics(), &[1.0, 1.25], y_true[0], N, DT);
        let y_gold = floats(&expected["rollout_h1.25"]);
        let worst = y
            .iter()
            .zip(&y_gold)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            worst < 1e-12,
            "{key}: rollout at h = 1.25 differs by {worst:e} m"
        );

        for h in [0.5, 1.0, 1.5, 1.25] {
            let (_, y_true) = demo(h);
            let y = rollout_axis(&axis, &basis, &dynamics(), &[1.0, h], y_true[0], N, DT);
            let e = rmse(&y, &y_true);
            let e_gold = expected[format!("rmse_h{h:?}")].as_f64().expect("rmse");
            assert!(
                (e - e_gold).abs() < 1e-12,
                "{key} h = {h}: RMSE {e} vs golden {e_gold}"
            );
            // The sanity bound of the reference: reproduction within about 2 mm.
            assert!(e < 2.25e-3, "{key} h = {h}: RMSE {e} m");
        }
    }
}

// Part A: the standard DMP of movement_primitives 0.9.1, which checks the shared machinery against an
// independent library: demo Y = [mj(s) + 0.05 sin(2πs), 0.5 mj(s)], 101 samples over 1 s, 10 weights.

const FIXTURE_A: &str = include_str!("fixtures/dmp_golden_partA.json");

#[test]
fn standard_dmp_reproduces_movement_primitives() {
    use sous_slice_dmp::standard::{Integrator, StandardDmp};
    let v: Value = serde_json::from_str(FIXTURE_A).expect("fixture is JSON");
    let g = &v["partA_movement_primitives"];
    let t = floats(&g["demo_T"]);
    let rows: Vec<Vec<f64>> = g["demo_Y"]
        .as_array()
        .expect("rows")
        .iter()
        .map(floats)
        .collect();
    let cols: Vec<Vec<f64>> = (0..2)
        .map(|d| rows.iter().map(|r| r[d]).collect())
        .collect();
    let col_refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    for (key, reg) in [("reg_0", 0.0), ("reg_0.001", 1e-3)] {
        let dmp = StandardDmp::imitate(&t, &col_refs, 10, reg).expect("imitate");
        for (a, b) in dmp.centers.iter().zip(floats(&g["params"]["centers"])) {
            assert!((a - b).abs() < 1e-15);
        }
        let w_gold: Vec<Vec<f64>> = g[key]["weights"]
            .as_array()
            .expect("rows")
            .iter()
            .map(floats)
            .collect();
        for (row, gold) in dmp.weights.iter().zip(&w_gold) {
            for (a, b) in row.iter().zip(gold) {
                // Weights reach ±1100; this is a relative 1e−12.
                assert!((a - b).abs() < 1e-9, "{key}: weight {a} vs {b}");
            }
        }
        for (name, integrator) in [
            ("euler", Integrator::Euler { int_dt: 0.001 }),
            ("rk4", Integrator::Rk4),
        ] {
            let (times, y) = dmp.open_loop(0.01, integrator);
            assert_eq!(times.len(), rows.len());
            let gold: Vec<Vec<f64>> = g[key][format!("Y_{name}")]
                .as_array()
                .expect("rows")
                .iter()
                .map(floats)
                .collect();
            let mut worst = 0.0f64;
            let mut sq = 0.0;
            for ((yr, gr), demo) in y.iter().zip(&gold).zip(&rows) {
                for d in 0..2 {
                    worst = worst.max((yr[d] - gr[d]).abs());
                    sq += (yr[d] - demo[d]).powi(2);
                }
            }
            let rmse = (sq / (2 * rows.len()) as f64).sqrt();
            let rmse_gold = g[key][format!("rmse_{name}")].as_f64().expect("rmse");
            assert!(
                worst < 1e-12,
                "{key} {name}: trajectory differs by {worst:e}"
            );
            assert!(
                (rmse - rmse_gold).abs() < 1e-12,
                "{key} {name}: RMSE {rmse} vs {rmse_gold}"
            );
        }
    }
}
