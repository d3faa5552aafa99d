//! `Bocpd` against the golden reference (`fixtures/bocpd_golden.json`, a trimmed copy of the file
//! `golden/bocpd_crosscheck.py` writes): a numpy/scipy transcription of Adams & MacKay's Algorithm 1
//! on 300 samples, N(0, 1)×100, N(4, 1)×100, N(−1, 0.5²)×100, with λ = 100, μ0 = 0, κ0 = α0 = β0 = 1.
//! Then the bounded window against the exact posterior, and the refusals.

use serde_json::Value;
use sous_changepoint::{
    Bocpd, ChangepointOptions, ConstantHazard, Detector, Error, NormalGamma, changepoints,
};

const FIXTURE: &str = include_str!("fixtures/bocpd_golden.json");

/// The reference's tolerance on probabilities (absolute).
const TOL: f64 = 1e-12;

struct Golden {
    x: Vec<f64>,
    prior: NormalGamma,
    hazard: ConstantHazard,
    map: Vec<usize>,
    p_r0: Vec<f64>,
    column_100: Vec<f64>,
    column_101: Vec<f64>,
    changepoints: Vec<usize>,
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn indices(v: &Value) -> Vec<usize> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| usize::try_from(x.as_u64().expect("index")).expect("fits"))
        .collect()
}

fn golden() -> Golden {
    let v: Value = serde_json::from_str(FIXTURE).expect("fixture is JSON");
    let p = &v["params"];
    let num = |k: &str| p[k].as_f64().expect("parameter");
    Golden {
        x: floats(&v["x"]),
        prior: NormalGamma {
            mu0: num("mu0"),
            kappa0: num("kappa0"),
            alpha0: num("alpha0"),
            beta0: num("beta0"),
        },
        hazard: ConstantHazard {
            lambda: num("hazard_lambda"),
        },
        map: indices(&v["ref_map_runlength"]),
        p_r0: floats(&v["ref_P_r0"]),
        column_100: floats(&v["ref_column_100"]),
        column_101: floats(&v["ref_column_101"]),
        changepoints: indices(&v["ref_detected_changepoints_(MAP drop)"]),
    }
}

/// Every column R[·, 0..=T] of a model run over `x`, column 0 being the prior.
fn columns(model: &mut Bocpd, x: &[f64]) -> Vec<Vec<f64>> {
    let mut cols = vec![model.posterior().to_vec()];
    for &v in x {
        cols.push(model.update(v).expect("finite sample").to_vec());
    }
    cols
}

fn argmax(col: &[f64]) -> usize {
    let mut best = 0;
    for (r, &p) in col.iter().enumerate() {
        if p > col[best] {
            best = r;
        }
    }
    best
}

/// max_r |a[r] − b[r]|, the shorter one padded with zeros (the reference stores columns as rows of
/// a (T + 1)² matrix, zero past run length t).
fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    (0..a.len().max(b.len()))
        .map(|r| (a.get(r).unwrap_or(&0.0) - b.get(r).unwrap_or(&0.0)).abs())
        .fold(0.0, f64::max)
}

fn exact(g: &Golden) -> Bocpd {
    Bocpd::new(g.prior, g.hazard).expect("golden parameters are valid")
}

#[test]
fn fixture_is_the_documented_signal() {
    let g = golden();
    assert_eq!(g.x.len(), 300);
    assert_eq!((g.map.len(), g.p_r0.len()), (301, 301));
    assert_eq!((g.column_100.len(), g.column_101.len()), (102, 103));
    assert_eq!(g.hazard.lambda, 100.0);
}

#[test]
fn map_run_length_matches_all_301_columns() {
    let g = golden();
    let mut model = exact(&g);
    let mut map = vec![model.map_run_length()];
    for &v in &g.x {
        model.update(v).expect("finite sample");
        map.push(model.map_run_length());
    }
    assert_eq!(map[0], 0, "column 0 is the prior");
    let first_diff = map.iter().zip(&g.map).position(|(a, b)| a != b);
    assert_eq!(first_diff, None, "ours {map:?}\nref  {:?}", g.map);
}

#[test]
fn p_r0_matches_to_1e_12() {
    let g = golden();
    let cols = columns(&mut exact(&g), &g.x);
    for (t, (col, want)) in cols.iter().zip(&g.p_r0).enumerate() {
        assert!(
            (col[0] - want).abs() <= TOL,
            "P(r_{t} = 0) = {}, ref {want}",
            col[0]
        );
    }
}

#[test]
fn columns_100_and_101_match_to_1e_12() {
    let g = golden();
    let cols = columns(&mut exact(&g), &g.x);
    assert_eq!((cols[100].len(), cols[101].len()), (101, 102));
    for (t, want) in [(100, &g.column_100), (101, &g.column_101)] {
        let d = max_abs_diff(&cols[t], want);
        assert!(d <= TOL, "column {t}: max |ΔR| = {d:e}");
        // The reference's extra row is the zero past run length t.
        assert_eq!(want[t + 1], 0.0);
    }
    // Every column is a distribution.
    for (t, col) in cols.iter().enumerate() {
        let sum: f64 = col.iter().sum();
        assert!((sum - 1.0).abs() < 1e-13, "column {t} sums to {sum}");
    }
}

#[test]
fn changepoints_are_at_101_and_201() {
    let g = golden();
    let mut model = exact(&g);
    let cps = changepoints(&mut model, &g.x, &ChangepointOptions::default()).expect("finite");
    let t: Vec<usize> = cps.iter().map(|c| c.t).collect();
    assert_eq!(t, g.changepoints);
    assert_eq!(g.changepoints, [101, 201]);
    // The new segments begin at the samples where the generator switched distribution.
    let starts: Vec<usize> = cps.iter().map(|c| c.start).collect();
    assert_eq!(starts, [100, 200]);
    for cp in &cps {
        assert_eq!((cp.run_length, cp.previous_run_length), (1, 100));
    }
    // P(the 100-sample run has ended) one sample into the new segment: 0.963 at t = 101 (N(4, 1)
    // after N(0, 1)), 0.9998 at t = 201 (the narrower N(−1, 0.5²)). A threshold between them keeps
    // only the second.
    assert!((cps[0].probability - 0.963).abs() < 1e-3, "{:?}", cps[0]);
    assert!((cps[1].probability - 0.9998).abs() < 1e-4, "{:?}", cps[1]);
    let strict = ChangepointOptions {
        min_probability: 0.99,
        ..ChangepointOptions::default()
    };
    model.reset();
    let kept = changepoints(&mut model, &g.x, &strict).expect("finite");
    assert_eq!(kept.iter().map(|c| c.t).collect::<Vec<_>>(), [201]);
}

#[test]
fn online_detector_agrees_with_the_batch() {
    let g = golden();
    let mut detector = Detector::new(exact(&g), ChangepointOptions::default()).expect("options");
    let mut t = Vec::new();
    for &v in &g.x {
        if let Some(cp) = detector.push(v).expect("finite") {
            t.push(cp.t);
        }
    }
    assert_eq!(t, [101, 201]);
    assert_eq!(detector.bocpd().observations(), 300);
}

/// With run lengths bounded by n, the MAP run lengths and changepoints equal the exact ones as long
/// as n is at least the longest MAP run (100 here), and max_t,r |ΔR| stays within a bound that
/// falls steeply as n grows past the segment length. Measured: 3.69e-2 at n = 100 (at t = 101 the
/// exact posterior still gives 3.7 % to the 101-sample run, which the window folds into r = 100), 8.0e-4 at 101,
/// 1.6e-14 at 105, 6.2e-37 at 128, exactly 0 at 300 (nothing to fold). The bounds are those rounded
/// up.
#[test]
fn bounded_window_agrees_with_the_exact_reference() {
    let g = golden();
    let exact_cols = columns(&mut exact(&g), &g.x);
    let exact_cps =
        changepoints(&mut exact(&g), &g.x, &ChangepointOptions::default()).expect("finite");
    for (n, bound) in [
        (100, 4e-2),
        (101, 1e-3),
        (105, 1e-13),
        (128, 1e-30),
        (300, 0.0),
    ] {
        let mut model = exact(&g).with_max_run_length(n).expect("window");
        let cols = columns(&mut model, &g.x);
        let map: Vec<usize> = cols.iter().map(|c| argmax(c)).collect();
        assert_eq!(map, g.map, "MAP run lengths with window {n}");
        assert!(cols.iter().all(|c| c.len() <= n + 1));
        let worst = cols
            .iter()
            .zip(&exact_cols)
            .map(|(a, b)| max_abs_diff(a, b))
            .fold(0.0, f64::max);
        assert!(
            worst <= bound,
            "window {n}: max |ΔR| = {worst:e} > {bound:e}"
        );
        model.reset();
        let cps = changepoints(&mut model, &g.x, &ChangepointOptions::default()).expect("finite");
        assert_eq!(cps.iter().map(|c| c.t).collect::<Vec<_>>(), [101, 201]);
        // When the old run was the folded slot (n = 100) the probability that it ended leaves that
        // slot out, and with it the exact mass of run length n: 0.96290 against the exact 0.96313
        // at t = 101. For the larger windows it is the exact one.
        let tol = if n == 100 { 3e-4 } else { 1e-10 };
        for (w, e) in cps.iter().zip(&exact_cps) {
            assert!(
                (w.probability - e.probability).abs() < tol,
                "{w:?} vs {e:?}"
            );
        }
    }
    // A window shorter than the segments folds the long runs into r = n: the MAP settles at n
    // instead of following the exact 100.
    let mut short = exact(&g).with_max_run_length(50).expect("window");
    let cols = columns(&mut short, &g.x);
    assert_eq!(argmax(&cols[100]), 50);
    assert_eq!(cols[100].len(), 51);
}

/// Uniform noise in ±1 from xorshift64 (deterministic, independent of the golden signal).
fn noise(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            2.0 * (s >> 11) as f64 / (1u64 << 53) as f64 - 1.0
        })
        .collect()
}

/// Segments far longer than the window (1500 samples, window 200): the folded window reports the
/// same three changes as the exact posterior, at the same samples, and nothing else once drops
/// of under 50 samples are ignored. (Dropping the long runs' mass instead of folding it gives well
/// over a thousand MAP drops on such a signal, for windows of 50 to 500.)
#[test]
fn a_window_shorter_than_the_segments_finds_the_same_changes() {
    let g = golden();
    let means = [0.0, 2.0, -1.0, 1.0];
    let x: Vec<f64> = noise(6000, 0x853c_49e6_748f_ea9b)
        .iter()
        .enumerate()
        .map(|(i, e)| means[i / 1500] + e)
        .collect();
    let options = ChangepointOptions {
        min_drop: 50,
        ..ChangepointOptions::default()
    };
    let starts = |model: &mut Bocpd| -> Vec<usize> {
        changepoints(model, &x, &options)
            .expect("finite")
            .iter()
            .map(|c| c.start)
            .collect()
    };
    let exact_starts = starts(&mut exact(&g));
    let windowed = starts(&mut exact(&g).with_max_run_length(200).expect("window"));
    assert_eq!(windowed, exact_starts);
    assert_eq!(windowed.len(), 3, "{windowed:?}");
    for (s, want) in windowed.iter().zip([1500, 3000, 4500]) {
        assert!(s.abs_diff(want) <= 5, "{windowed:?}");
    }
}

#[test]
fn a_long_bounded_stream_stays_a_distribution() {
    let g = golden();
    let mut model = exact(&g).with_max_run_length(200).expect("window");
    // 10⁵ samples: the golden signal repeated, so it has a change every 100 samples.
    for k in 0..100_000 {
        model.update(g.x[k % 300]).expect("finite");
    }
    let col = model.posterior();
    let sum: f64 = col.iter().sum();
    assert!((sum - 1.0).abs() < 1e-12, "sum {sum}");
    assert!(col.iter().all(|p| p.is_finite() && *p >= 0.0));
    // 10⁵ ≡ 100 (mod 300): the last 100 samples are the whole N(0, 1) segment, and the change into it
    // (from N(−1, 0.5²)) is clear.
    assert_eq!(model.map_run_length(), 100);
}

#[test]
fn an_outlier_nothing_explains_restarts_the_run() {
    let g = golden();
    // H = 1e-300: the prior run's mass is 1e-300 and every long run gives the outlier a density
    // far below f64's range relative to the prior's; this takes the log-space path.
    let hazard = ConstantHazard { lambda: 1e300 };
    let mut model = Bocpd::new(g.prior, hazard).expect("valid");
    for &v in &g.x[..100] {
        model.update(v).expect("finite");
    }
    let col = model.update(1e8).expect("finite outlier").to_vec();
    let sum: f64 = col.iter().sum();
    assert!((sum - 1.0).abs() < 1e-12, "sum {sum}");
    assert_eq!(argmax(&col), 1, "only a fresh run explains 1e8");
}

#[test]
fn invalid_parameters_are_rejected_with_what_was_wrong() {
    let g = golden();
    let cases = [
        (
            NormalGamma {
                mu0: f64::NAN,
                ..g.prior
            },
            "mu0",
        ),
        (
            NormalGamma {
                kappa0: 0.0,
                ..g.prior
            },
            "kappa0",
        ),
        (
            NormalGamma {
                alpha0: -1.0,
                ..g.prior
            },
            "alpha0",
        ),
        (
            NormalGamma {
                beta0: f64::INFINITY,
                ..g.prior
            },
            "beta0",
        ),
    ];
    for (prior, name) in cases {
        let err = Bocpd::new(prior, g.hazard).expect_err("invalid prior");
        assert!(
            matches!(err, Error::InvalidPrior { name: n, .. } if n == name),
            "{name}: {err}"
        );
        assert!(err.to_string().contains(name), "{err}");
    }
    for lambda in [0.5, 0.0, -3.0, f64::NAN, f64::INFINITY] {
        let err = Bocpd::new(g.prior, ConstantHazard { lambda }).expect_err("invalid hazard");
        assert!(matches!(err, Error::InvalidHazard { .. }), "{err}");
    }
    assert_eq!(
        exact(&g).with_max_run_length(0).expect_err("empty window"),
        Error::InvalidMaxRunLength { max: 0 }
    );
}

#[test]
fn non_finite_and_overflowing_observations_leave_the_state_untouched() {
    let g = golden();
    let mut model = exact(&g);
    for &v in &g.x[..50] {
        model.update(v).expect("finite");
    }
    let before = model.posterior().to_vec();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let err = model.update(bad).expect_err("non-finite");
        assert!(
            matches!(err, Error::NonFiniteObservation { index: 50, .. }),
            "{err}"
        );
    }
    // Finite, but its squared deviation overflows f64.
    let err = model.update(1e200).expect_err("overflow");
    assert!(matches!(err, Error::Overflow { index: 50, .. }), "{err}");
    assert_eq!(model.posterior(), &before[..]);
    assert_eq!(model.observations(), 50);
    // The rest of the stream gives exactly what an uninterrupted run gives.
    for &v in &g.x[50..] {
        model.update(v).expect("finite");
    }
    let clean = columns(&mut exact(&g), &g.x);
    assert_eq!(model.posterior(), &clean[300][..]);
}
