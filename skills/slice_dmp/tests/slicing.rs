//! Behaviour of the slicing DMP on the shipped demonstrations: reproduction, the features' effect,
//! chaining, and the shipped files being what the documented commands make.

use std::path::PathBuf;

use sous_slice_dmp::teach::{SHIPPED_COUNT, SHIPPED_SEED};
use sous_slice_dmp::{
    FitOptions, Fitted, Phi, SliceDmp, StrokeChain, TeachingStyle, Trajectory, fit_slice_dmp,
    generate_demos, rollout,
};

fn crate_file(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn shipped_demos() -> Vec<Trajectory> {
    (0..SHIPPED_COUNT)
        .map(|i| {
            Trajectory::read_csv(&crate_file(&format!("demos/demo_{i:02}.csv")))
                .expect("shipped demonstration reads")
        })
        .collect()
}

fn fitted() -> Fitted {
    fit_slice_dmp(&shipped_demos(), &FitOptions::default()).expect("fit")
}

fn half_peak_to_peak(v: &[f64]) -> f64 {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (hi - lo) / 2.0
}

fn drop(v: &[f64]) -> f64 {
    v[0] - v[v.len() - 1]
}

#[test]
fn shipped_demonstrations_are_the_generator_output() {
    let generated = generate_demos(&TeachingStyle::default(), SHIPPED_SEED, SHIPPED_COUNT);
    for (i, (shipped, made)) in shipped_demos().iter().zip(&generated).enumerate() {
        assert_eq!(shipped.len(), made.len(), "demo {i}: sample count");
        for k in 0..made.len() {
            for (a, b) in [
                (shipped.t[k], made.t[k]),
                (shipped.x[k], made.x[k]),
                (shipped.y[k], made.y[k]),
                (shipped.z[k], made.z[k]),
            ] {
                // The CSV keeps positions to 0.1 µm.
                assert!((a - b).abs() < 1e-7, "demo {i} sample {k}: {a} vs {b}");
            }
        }
    }
}

#[test]
fn shipped_stroke_is_the_fit_of_the_shipped_demonstrations() {
    let shipped = SliceDmp::load(&crate_file("stroke.dmp.ron")).expect("stroke.dmp.ron loads");
    let dmp = fitted().dmp;
    assert!((shipped.tau - dmp.tau).abs() < 1e-12);
    assert!((shipped.phi.x - dmp.phi.x).abs() < 1e-9 && (shipped.phi.z - dmp.phi.z).abs() < 1e-9);
    for (a, b) in [(&shipped.x, &dmp.x), (&shipped.z, &dmp.z)] {
        for (ra, rb) in a.weights.iter().zip(&b.weights) {
            for (wa, wb) in ra.iter().zip(rb) {
                assert!((wa - wb).abs() < 1e-9, "weight {wa} vs {wb}");
            }
        }
    }
}

#[test]
fn fit_reproduces_each_demonstration_within_two_and_a_half_millimetres() {
    let f = fitted();
    assert_eq!(f.demos.len(), SHIPPED_COUNT);
    // The bound is the generator's spread, not the shipped seed's luck: over 300 seeds the worst
    // demonstration's X RMSE has its 10/50/90 % quantiles at 1.43/1.93/2.46 mm (the timing skew of a
    // demonstration is what one DMP cannot follow).
    for (i, d) in f.demos.iter().enumerate() {
        assert!(d.rmse_x < 2.5e-3, "demo {i}: X RMSE {} m", d.rmse_x);
        assert!(d.rmse_z < 1.0e-3, "demo {i}: Z RMSE {} m", d.rmse_z);
    }
    let info = f.dmp.fit.as_ref().expect("fit info");
    assert!(info.rmse_x < 1.5e-3 && info.rmse_z < 0.5e-3, "{info:?}");
    assert!(f.warnings.is_empty(), "{:?}", f.warnings);
}

#[test]
fn rollout_at_the_fitted_phi_reproduces_the_mean_stroke() {
    let demos = shipped_demos();
    let dmp = fitted().dmp;
    let traj = rollout(&dmp, dmp.phi, 0.001, 1).expect("rollout");
    // The stroke's size is what phi says it is.
    assert!((half_peak_to_peak(&traj.x) - 0.01 * dmp.phi.x).abs() < 0.5e-3);
    assert!((drop(&traj.z) - 0.01 * dmp.phi.z).abs() < 0.3e-3);
    // Against the demonstrations averaged over normalised time (each relative to its start).
    let n = traj.len();
    let (mut ex, mut ez) = (0.0, 0.0);
    for k in 0..n {
        let s = k as f64 / (n - 1) as f64;
        let (mut mx, mut mz) = (0.0, 0.0);
        for d in &demos {
            let t_end = d.t[d.len() - 1];
            let j = ((s * t_end / 0.01).round() as usize).min(d.len() - 1);
            mx += (d.x[j] - d.x[0]) / demos.len() as f64;
            mz += (d.z[j] - d.z[0]) / demos.len() as f64;
        }
        ex += (traj.x[k] - traj.x[0] - mx).powi(2);
        ez += (traj.z[k] - traj.z[0] - mz).powi(2);
    }
    let (ex, ez) = ((ex / n as f64).sqrt(), (ez / n as f64).sqrt());
    assert!(
        ex < 1.5e-3 && ez < 0.5e-3,
        "RMSE to the mean stroke: x {ex} m, z {ez} m"
    );
    // A plain rollout starts where the demonstrations started on average, and holds Y there.
    assert_eq!([traj.x[0], traj.y[0], traj.z[0]], dmp.start);
    assert!(traj.y.iter().all(|&y| y == dmp.start[1]));
    assert!((traj.t[n - 1] - dmp.duration()).abs() < 1e-3);
}

#[test]
fn phi_x_scales_the_lateral_amplitude_only() {
    let dmp = fitted().dmp;
    let base = rollout(&dmp, Phi { x: 3.0, z: 1.5 }, 0.001, 1).expect("rollout");
    for phi_x in [1.5, 2.0, 4.0, 5.0] {
        let t = rollout(&dmp, Phi { x: phi_x, z: 1.5 }, 0.001, 1).expect("rollout");
        let amp = half_peak_to_peak(&t.x);
        assert!(
            (amp - 0.01 * phi_x).abs() < 0.6e-3,
            "phi_x {phi_x}: amplitude {amp} m"
        );
        assert_eq!(t.z, base.z, "phi_x must not change Z");
    }
}

#[test]
fn phi_z_scales_the_height_displacement_only() {
    let dmp = fitted().dmp;
    let base = rollout(&dmp, Phi { x: 3.0, z: 1.5 }, 0.001, 1).expect("rollout");
    for phi_z in [0.5, 1.0, 2.0, 3.0] {
        let t = rollout(&dmp, Phi { x: 3.0, z: phi_z }, 0.001, 1).expect("rollout");
        let depth = drop(&t.z);
        assert!(
            (depth - 0.01 * phi_z).abs() < 0.3e-3,
            "phi_z {phi_z}: depth {depth} m"
        );
        assert_eq!(t.x, base.x, "phi_z must not change X");
    }
}

#[test]
fn rollout_agrees_across_steps() {
    let dmp = fitted().dmp;
    let fine = rollout(&dmp, dmp.phi, 0.0005, 1).expect("rollout");
    for dt in [0.001, 0.002, 0.01] {
        let t = rollout(&dmp, dmp.phi, dt, 1).expect("rollout");
        let ratio = (dt / 0.0005).round() as usize;
        let mut worst = 0.0f64;
        for k in 0..t.len() {
            let j = (k * ratio).min(fine.len() - 1);
            worst = worst
                .max((t.x[k] - fine.x[j]).abs())
                .max((t.z[k] - fine.z[j]).abs());
        }
        assert!(
            worst < 2e-3 * (dt / 0.01).max(0.1),
            "dt {dt}: differs by {worst} m"
        );
    }
}

#[test]
fn chained_strokes_are_continuous_and_keep_going_down() {
    let dmp = fitted().dmp;
    let phi = Phi { x: 3.0, z: 1.5 };
    let strokes = 4;
    let mut chain = StrokeChain::new(dmp, phi, 0.001).expect("chain");
    let per = chain.steps_per_stroke() as usize;
    let mut samples = Vec::with_capacity(per * strokes);
    for _ in 0..per * strokes {
        samples.push(chain.step());
    }
    let dv = |a: &sous_slice_dmp::StrokeSample, b: &sous_slice_dmp::StrokeSample| {
        ((b.velocity[0] - a.velocity[0]).powi(2) + (b.velocity[2] - a.velocity[2]).powi(2)).sqrt()
    };
    let dp = |a: &sous_slice_dmp::StrokeSample, b: &sous_slice_dmp::StrokeSample| {
        ((b.offset[0] - a.offset[0]).powi(2) + (b.offset[2] - a.offset[2]).powi(2)).sqrt()
    };
    let mut interior_dv = 0.0f64;
    let mut interior_dp = 0.0f64;
    let mut boundary_dv = 0.0f64;
    let mut boundary_dp = 0.0f64;
    for k in 1..samples.len() {
        let (a, b) = (&samples[k - 1], &samples[k]);
        if a.stroke_done {
            assert_eq!(b.stroke, a.stroke + 1);
            boundary_dv = boundary_dv.max(dv(a, b));
            boundary_dp = boundary_dp.max(dp(a, b));
        } else {
            assert_eq!(b.stroke, a.stroke);
            interior_dv = interior_dv.max(dv(a, b));
            interior_dp = interior_dp.max(dp(a, b));
        }
    }
    assert!(
        boundary_dp <= interior_dp,
        "position jumps at a stroke boundary: {boundary_dp} m"
    );
    assert!(
        boundary_dv <= 2.0 * interior_dv,
        "velocity jumps at a stroke boundary: {boundary_dv} m/s"
    );
    let done: Vec<usize> = (0..samples.len())
        .filter(|&k| samples[k].stroke_done)
        .collect();
    assert_eq!(done, (1..=strokes).map(|s| s * per - 1).collect::<Vec<_>>());
    // Each stroke starts where the previous one ended and goes down by about phi_z.
    for s in 1..=strokes {
        let end = &samples[s * per - 1];
        assert!(
            (end.stroke_offset[2] + 0.01 * phi.z).abs() < 0.5e-3,
            "stroke {s}: {end:?}"
        );
        assert!((end.offset[2] + s as f64 * 0.01 * phi.z).abs() < s as f64 * 0.5e-3);
        assert!(
            end.stroke_offset[0].abs() < 1e-3,
            "stroke {s} does not return laterally"
        );
        assert!(samples.iter().all(|p| p.offset[1] == 0.0));
    }
}

#[test]
fn a_limited_chain_finishes_and_holds() {
    let dmp = fitted().dmp;
    let mut chain = StrokeChain::new(dmp, Phi { x: 3.0, z: 1.5 }, 0.001)
        .expect("chain")
        .with_max_strokes(2);
    let per = chain.steps_per_stroke();
    let mut last = chain.step();
    for _ in 1..2 * per {
        last = chain.step();
    }
    assert!(last.finished && last.stroke_done && last.stroke == 1);
    let held = chain.step();
    assert!(held.finished && !held.stroke_done);
    assert_eq!(held.offset, last.offset);
    assert_eq!(held.velocity, [0.0; 3]);
    chain.reset();
    assert!(!chain.finished());
    assert_eq!(chain.step().stroke, 0);
}

#[test]
fn new_phi_applies_from_the_next_stroke() {
    let dmp = fitted().dmp;
    let a = Phi { x: 3.0, z: 1.5 };
    let b = Phi { x: 5.0, z: 0.5 };
    let mut reference = StrokeChain::new(dmp.clone(), a, 0.001).expect("chain");
    let mut chain = StrokeChain::new(dmp, a, 0.001).expect("chain");
    let per = chain.steps_per_stroke();
    chain.step();
    reference.step();
    chain.set_phi(b).expect("finite phi");
    let mut second = Vec::new();
    for k in 1..2 * per {
        let s = chain.step();
        let r = reference.step();
        if k < per {
            assert_eq!(s.offset, r.offset, "the first stroke keeps its features");
        } else {
            second.push(s.stroke_offset);
        }
    }
    assert_eq!(chain.phi(), b);
    let xs: Vec<f64> = second.iter().map(|o| o[0]).collect();
    let zs: Vec<f64> = second.iter().map(|o| o[2]).collect();
    assert!((half_peak_to_peak(&xs) - 0.05).abs() < 1e-3);
    assert!((-zs[zs.len() - 1] - 0.005).abs() < 0.5e-3);
}

#[test]
fn a_chain_refuses_bad_arguments() {
    let dmp = fitted().dmp;
    assert!(
        StrokeChain::new(
            dmp.clone(),
            Phi {
                x: f64::NAN,
                z: 1.0
            },
            0.001
        )
        .is_err()
    );
    assert!(StrokeChain::new(dmp.clone(), Phi { x: 1.0, z: 1.0 }, 0.0).is_err());
    assert!(StrokeChain::new(dmp.clone(), Phi { x: 1.0, z: 1.0 }, 10.0).is_err());
    let mut bad = dmp;
    bad.tau = -1.0;
    assert!(StrokeChain::new(bad, Phi { x: 1.0, z: 1.0 }, 0.001).is_err());
}
