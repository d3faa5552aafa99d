//! The backend contract: determinism by seed, observation layout, ground truth, faults, setup and food
//! files with located errors.

mod common;

use common::{setup_path, sim};
use sous_api::{Backend, ContactState, Observation};
use sous_sim::scripted::{CutPlan, run_plan};
use sous_sim::{
    Fault, FaultStream, FoodLibrary, Nuisances, SimBackend, SimError, SimOptions, SimSetup,
};
use std::path::PathBuf;

fn record(seed: u64, seconds: f64) -> (Vec<u8>, Vec<u8>) {
    let mut s = sim("cucumber", seed, true);
    let mut audio = Vec::new();
    let mut wrench = Vec::new();
    run_plan(&mut s, CutPlan::default(), seconds, |_, obs| {
        for v in &obs.audio.samples {
            audio.extend_from_slice(&v.to_le_bytes());
        }
        for a in &obs.arms {
            for v in a
                .wrench
                .to_vector()
                .iter()
                .chain(std::iter::once(&a.wrench_t))
            {
                wrench.extend_from_slice(&v.to_le_bytes());
            }
        }
    })
    .expect("steps");
    (audio, wrench)
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let (a1, w1) = record(42, 5.0);
    let (a2, w2) = record(42, 5.0);
    let (a3, w3) = record(43, 5.0);
    assert!(
        a1.len() > 4 * 44100 * 4 * 4,
        "too little audio: {}",
        a1.len()
    );
    assert!(a1 == a2, "audio differs between runs of one seed");
    assert!(w1 == w2, "wrench differs between runs of one seed");
    assert!(a1 != a3 && w1 != w3, "another seed gives the same episode");
}

#[test]
fn observations_have_the_advertised_layout() {
    let mut s = sim("tomato", 1, true);
    let info = s.info().clone();
    assert_eq!(
        info.arms
            .iter()
            .map(|a| a.name.as_str())
            .collect::<Vec<_>>(),
        ["knife", "tong"]
    );
    assert_eq!(info.mics.len(), 4);
    assert_eq!(info.audio_rate, 44100.0);
    assert_eq!(info.wrench_rate, 100.0);
    assert!(info.capabilities.ground_truth);
    let mut obs = Observation::default();
    let mut frames = 0usize;
    let mut wrench_updates = 0;
    let mut last_wt;
    let hold: Vec<_> = {
        s.observe(&mut obs).expect("observe");
        obs.arms
            .iter()
            .map(|a| sous_api::ArmCommand::hold(a.pose))
            .collect()
    };
    assert_eq!(
        obs.arms[0].wrench_t, 0.0,
        "an estimate exists before the first step"
    );
    last_wt = obs.arms[0].wrench_t;
    for _ in 0..1000 {
        s.step(&hold).expect("step");
        s.observe(&mut obs).expect("observe");
        assert_eq!(obs.audio.channels, 4);
        assert_eq!(obs.audio.first_frame as usize, frames);
        frames += obs.audio.frames();
        if obs.arms[0].wrench_t != last_wt {
            wrench_updates += 1;
            last_wt = obs.arms[0].wrench_t;
        }
        assert!(
            obs.audio
                .samples
                .iter()
                .all(|v| v.is_finite() && v.abs() <= 1.0)
        );
    }
    assert_eq!(frames, 44100);
    assert_eq!(wrench_updates, 100);
    assert!((s.now() - 1.0).abs() < 1e-9);
    // At rest in air the wrench reads a bias of a few newtons, not zero, and no contact.
    let f = obs.arms[0].wrench.force.norm();
    assert!(f > 0.05 && f < 6.0, "bias {f}");
    let gt = s.ground_truth().expect("gt");
    assert_eq!(gt.contact, ContactState::InAir);
    assert_eq!(gt.food.as_deref(), Some("tomato"));
    // A wrong number of commands is refused.
    assert!(s.step(&hold[..1]).is_err());
}

#[test]
fn ground_truth_follows_a_cut() {
    let mut s = sim("cucumber", 5, false);
    let mut seen = std::collections::HashSet::new();
    run_plan(
        &mut s,
        CutPlan {
            slices: 1,
            ..CutPlan::default()
        },
        20.0,
        |sim, _| {
            seen.insert(sim.ground_truth().expect("gt").contact);
        },
    )
    .expect("steps");
    for c in [
        ContactState::InAir,
        ContactState::SlicingObject,
        ContactState::HittingBoard,
    ] {
        assert!(seen.contains(&c), "{c:?} never happened: {seen:?}");
    }
    let gt = s.ground_truth().expect("gt");
    assert_eq!(gt.slices.len(), 1);
    assert!(gt.peak_force > 5.0);
}

fn with_faults(faults: Vec<Fault>) -> SimBackend {
    SimBackend::from_setup_file_with(
        setup_path(),
        &SimOptions {
            seed: 3,
            food: Some("cucumber".into()),
            faults,
            ..Default::default()
        },
    )
    .expect("builds")
}

#[test]
fn faults_happen_when_asked() {
    let mut s = with_faults(vec![
        Fault::MicDropout {
            mic: "board_a".into(),
            start: 0.2,
            duration: Some(0.1),
        },
        Fault::WrenchStall {
            arm: "knife".into(),
            start: 0.5,
            duration: Some(0.2),
        },
        Fault::WrenchSpike {
            arm: "knife".into(),
            at: 0.8,
            force: [0.0, 0.0, 150.0],
        },
        Fault::NanSample {
            stream: FaultStream::Wrench("knife".into()),
            at: 0.9,
        },
        Fault::NanSample {
            stream: FaultStream::Mic("tong".into()),
            at: 0.95,
        },
    ]);
    let mut obs = Observation::default();
    s.observe(&mut obs).expect("observe");
    let hold: Vec<_> = obs
        .arms
        .iter()
        .map(|a| sous_api::ArmCommand::hold(a.pose))
        .collect();
    let (mut dropout_zero, mut stalled, mut spiked, mut nan_w, mut nan_a) =
        (true, true, false, false, false);
    let mut wt_at_stall = None;
    for _ in 0..1000 {
        s.step(&hold).expect("step");
        s.observe(&mut obs).expect("observe");
        let t = obs.t;
        let a = &obs.audio;
        if t > 0.2 + 1e-9 && t < 0.3 - 1e-9 {
            dropout_zero &= (0..a.frames()).all(|n| a.samples[n * 4 + 2] == 0.0);
        }
        if t > 0.5 && t < 0.7 {
            let wt = *wt_at_stall.get_or_insert(obs.arms[0].wrench_t);
            stalled &= obs.arms[0].wrench_t == wt;
        }
        spiked |= obs.arms[0].wrench.force.z > 100.0;
        nan_w |= obs.arms[0].wrench.force.x.is_nan();
        nan_a |= a.samples.iter().any(|v| v.is_nan());
    }
    assert!(dropout_zero && stalled && spiked && nan_w && nan_a);
    // After the stall the stream moves on.
    assert!(obs.arms[0].wrench_t > 0.9);
}

#[test]
fn every_food_file_loads_and_the_classes_are_complete() {
    let lib = FoodLibrary::new(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../foods"));
    let names = lib.names().expect("food folder");
    let mut training = 0;
    for n in &names {
        let spec = lib.load(n).expect("loads");
        if spec.novel {
            assert!(
                ["peach", "pear", "jalapeno"].contains(&n.as_str()),
                "{n} is marked novel"
            );
        } else {
            training += 1;
        }
        if !spec.cuttable {
            assert!(
                spec.dmp.phi_x == 0.0 && spec.dmp.phi_z == 0.0 || n == "lemon_frozen",
                "{n}"
            );
        }
        // Each draws and has a body.
        let mut s = sim(n, 1, false);
        let st = s.food_state().expect("food");
        assert!(st.food.length > 0.0 && st.food.max_height() > 0.0);
        let mut obs = Observation::default();
        s.observe(&mut obs).expect("observe");
    }
    assert_eq!(training, 25, "{names:?}");
    for must in [
        "cucumber_old",
        "tomato_old",
        "lemon_frozen",
        "tofu",
        "corn",
        "spaghetti_squash",
    ] {
        assert!(names.iter().any(|n| n == must), "{must} missing");
    }
}

#[test]
fn each_seed_draws_another_instance() {
    let a = sim("potato", 1, false).food_state().expect("food").food;
    let b = sim("potato", 2, false).food_state().expect("food").food;
    assert!(a.e_star != b.e_star && a.length != b.length);
}

#[test]
fn setup_errors_are_located() {
    let text = std::fs::read_to_string(setup_path()).expect("setup");
    let bad = text.replacen("substeps: 10,", "substeps: ten,", 1);
    match SimSetup::from_str(&bad, std::path::Path::new("sim.ron")) {
        Err(SimError::Syntax { line, col, .. }) => {
            let expected = text
                .lines()
                .position(|l| l.contains("substeps: 10,"))
                .expect("line")
                + 1;
            assert_eq!(line, expected);
            assert!(col > 1);
        }
        other => panic!("{other:?}"),
    }
    let unknown = text.replacen("substeps: 10,", "substeps: 10, gravity: 9.81,", 1);
    assert!(matches!(
        SimSetup::from_str(&unknown, std::path::Path::new("sim.ron")),
        Err(SimError::Syntax { .. })
    ));
    let zero = text.replacen("control_rate: 1000.0,", "control_rate: 0.0,", 1);
    let e = SimSetup::from_str(&zero, std::path::Path::new("sim.ron"))
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("control_rate"), "{e}");
    let fault = text.replacen(
        "faults: [],",
        "faults: [MicDropout(mic: \"nose\", start: 0.0, duration: None)],",
        1,
    );
    let e = SimSetup::from_str(&fault, std::path::Path::new("sim.ron"))
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("nose"), "{e}");
    let food = SimBackend::from_setup_file_with(
        setup_path(),
        &SimOptions {
            food: Some("cucumbr".into()),
            ..Default::default()
        },
    );
    let e = food.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("did you mean `cucumber"), "{e}");
}

/// Every rate, count and size of a setup file is bounded to its documented range (RON's `NaN` and
/// `inf` literals included), and the message names the file and the field; the robot description
/// it names must be a tree with arms of seven joints.
#[test]
fn hostile_setup_values_are_refused_naming_the_field() {
    let text = std::fs::read_to_string(setup_path()).expect("setup");
    let mic = "Mic(name: \"tong\", mount: Tong, gain_db: 0.0, highpass_hz: 40.0, resonance_hz: 4500.0, noise_floor_dbfs: -66.0),";
    let many_mics: String = (0..17)
        .map(|i| mic.replace("\"tong\"", &format!("\"m{i}\"")))
        .collect();
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "audio_rate: 44100.0,",
            "audio_rate: 1e10,".into(),
            "audio_rate",
        ),
        (
            "control_rate: 1000.0,",
            "control_rate: 0.001,".into(),
            "control_rate",
        ),
        (
            "control_rate: 1000.0,",
            "control_rate: NaN,".into(),
            "control_rate",
        ),
        ("substeps: 10,", "substeps: 100000,".into(), "substeps"),
        (
            "contact_thresholds: (20.0, 20.0, 20.0, 25.0, 25.0, 25.0),",
            "contact_thresholds: (NaN, 20.0, 20.0, 25.0, 25.0, 25.0),".into(),
            "wrench.contact_thresholds[0]",
        ),
        (
            "payload_error: (0.1, 0.5),",
            "payload_error: (0.1, NaN),".into(),
            "wrench.payload_error[1]",
        ),
        ("rate: 100.0,", "rate: inf,".into(), "wrench.rate"),
        (
            "base: Pose(xyz: (0.55, -0.55, 0.0)",
            "base: Pose(xyz: (NaN, -0.55, 0.0)".into(),
            "arms[0] (`knife`).base.xyz[0]",
        ),
        (
            "cartesian_mass: 1.5,",
            "cartesian_mass: 1e9,".into(),
            "cartesian_mass",
        ),
        (
            "size: (0.35, 0.25, 0.02),",
            "size: (0.35, 0.25, 1e-9),".into(),
            "board.size[2]",
        ),
        (
            "Mode(hz: 255.0,",
            "Mode(hz: NaN,".into(),
            "knife.modes[0].hz",
        ),
        (
            "gain_spread_db: 6.0,",
            "gain_spread_db: -inf,".into(),
            "gain_spread_db",
        ),
        (
            "mode_spread: 0.07,",
            "mode_spread: 0.9,".into(),
            "board.mode_spread",
        ),
        (
            "yaw_deg: 10.0)",
            "yaw_deg: 90.0)".into(),
            "food_placement.yaw_deg",
        ),
        (
            "spread: (0.01, 0.02)",
            "spread: (0.01, NaN)".into(),
            "food_placement.spread[1]",
        ),
        (
            "events_per_s: 0.3",
            "events_per_s: -1.0".into(),
            "background.events_per_s",
        ),
        (
            "level_dbfs: (-70.0, -55.0)",
            "level_dbfs: (-50.0, -60.0)".into(),
            "background.level_dbfs[1]",
        ),
        (
            "Mode(hz: 2220.0, zeta: 0.012",
            "Mode(hz: 21000.0, zeta: 0.012".into(),
            "reaches the Nyquist frequency",
        ),
        (
            "stiffness: 3.0e6,",
            "stiffness: 0.0,".into(),
            "board.alternatives[0].stiffness",
        ),
        (
            "faults: [],",
            "faults: [WrenchStall(arm: \"knife\", start: NaN, duration: None)],".into(),
            "faults[0].start",
        ),
        (
            "faults: [],",
            "faults: [MicDropout(mic: \"tong\", start: 1.0, duration: Some(inf))],".into(),
            "faults[0].duration",
        ),
        (
            "idle_hz: 95.0,",
            "idle_hz: 1e30,".into(),
            "ego_noise.idle_hz",
        ),
        (
            "food: Some(\"cucumber\"),",
            "food: Some(\"../x\"),".into(),
            "food must be a food name",
        ),
        (mic, many_mics, "20 microphones; at most 16"),
    ];
    for (from, to, says) in &cases {
        assert!(text.contains(from), "sim.ron holds `{from}`");
        let bad = text.replacen(from, to, 1);
        match SimSetup::from_str(&bad, std::path::Path::new("sim.ron")) {
            Err(e @ SimError::Invalid { .. }) => {
                let shown = e.to_string();
                assert!(
                    shown.starts_with("sim.ron: ") && shown.contains(says),
                    "{to}: {shown}"
                );
            }
            other => panic!("{to}: {other:?}"),
        }
    }
    // The robot description: a joint that is its own parent, and a flange that is not a link.
    let dir = std::env::temp_dir().join(format!("sous-sim-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch");
    let urdf = std::fs::read_to_string(setup_path().with_file_name("panda.urdf")).expect("urdf");
    let own_parent = urdf.replacen(
        "<child link=\"panda_link2\"/>",
        "<child link=\"panda_link1\"/>",
        1,
    );
    assert_ne!(own_parent, urdf);
    std::fs::write(dir.join("panda.urdf"), own_parent).expect("write");
    let setup_file = dir.join("sim.ron");
    let setup = SimSetup::from_str(&text, &setup_file).expect("the shipped setup");
    let e = setup.check_robot(&setup_file).expect_err("cycle");
    assert!(e.to_string().contains("both parent and child"), "{e}");
    std::fs::write(dir.join("panda.urdf"), &urdf).expect("write");
    assert!(setup.check_robot(&setup_file).is_ok());
    let flange = text.replacen(
        "flange_link: \"panda_link8\"",
        "flange_link: \"panda_link3\"",
        1,
    );
    let setup = SimSetup::from_str(&flange, &setup_file).expect("parses");
    let e = setup.check_robot(&setup_file).expect_err("3 joints");
    assert!(e.to_string().contains("has 3 movable joints"), "{e}");
}

/// Every nuisance of `a` differs from `b`'s: the knife's sharpness, each arm's wrench bias (all six
/// axes) and payload error, each microphone's gain and both ego-noise levels.
fn assert_all_differ(a: &Nuisances, b: &Nuisances, what: &str) {
    assert_ne!(a.knife_bsi, b.knife_bsi, "{what}: knife sharpness");
    assert_eq!(a.wrench_bias.len(), 2);
    for (arm, (x, y)) in a.wrench_bias.iter().zip(&b.wrench_bias).enumerate() {
        for axis in 0..6 {
            assert_ne!(
                x[axis], y[axis],
                "{what}: arm {arm}'s wrench bias, axis {axis}"
            );
        }
    }
    for (arm, (x, y)) in a.payload_error.iter().zip(&b.payload_error).enumerate() {
        assert_ne!(x, y, "{what}: arm {arm}'s payload error");
    }
    assert_eq!(a.mic_gains_db.len(), 4);
    for (ch, (x, y)) in a.mic_gains_db.iter().zip(&b.mic_gains_db).enumerate() {
        assert_ne!(x, y, "{what}: microphone {ch}'s gain");
    }
    for k in 0..2 {
        assert_ne!(
            a.ego_levels[k], b.ego_levels[k],
            "{what}: ego-noise level {k}"
        );
    }
    assert_ne!(a.board.modes, b.board.modes, "{what}: the board's modes");
    assert_ne!(
        a.background_dbfs, b.background_dbfs,
        "{what}: the background"
    );
}

/// The nuisances keep the ranges they are drawn from.
fn assert_in_range(n: &Nuisances, setup: &SimSetup) {
    let [lo, hi] = setup.knife.sharpness_bsi;
    assert!((lo..hi).contains(&n.knife_bsi), "{n:?}");
    let [plo, phi] = setup.wrench.payload_error;
    assert!(n.payload_error.iter().all(|p| (plo..=phi).contains(p)));
    for b in &n.wrench_bias {
        assert!(
            b[..3]
                .iter()
                .all(|v| v.abs() <= 0.7 * setup.wrench.bias_force)
        );
        assert!(
            b[3..]
                .iter()
                .all(|v| v.abs() <= 0.7 * setup.wrench.bias_torque)
        );
    }
    let spread = setup.gain_spread_db;
    assert!(n.mic_gains_db.iter().all(|g| g.abs() <= spread));
    assert!(n.ego_levels.iter().all(|l| (0.7..1.3).contains(l)));
    let bg = setup.background.expect("the shipped setup has a kitchen");
    let db = n.background_dbfs.expect("a background level");
    assert!((bg.level_dbfs[0]..=bg.level_dbfs[1]).contains(&db), "{db}");
}

/// Foods whose files have the same fields (so the same number of draws) do not share the seed's
/// sensor biases, gains, ego-noise levels or knife sharpness.
#[test]
fn two_foods_on_one_seed_draw_their_own_nuisances() {
    for seed in [1, 2, 3] {
        for (a, b) in [
            ("carrot", "cucumber"),
            ("tomato", "tomato_old"),
            ("lemon", "orange"),
            ("carrot", "watermelon"),
        ] {
            let (sa, sb) = (sim(a, seed, false), sim(b, seed, false));
            let (na, nb) = (sa.nuisances(), sb.nuisances());
            assert_in_range(&na, sa.setup());
            assert_in_range(&nb, sb.setup());
            assert_all_differ(&na, &nb, &format!("{a} and {b} on seed {seed}"));
        }
    }
}

/// One food on two seeds: other nuisances and another instance.
#[test]
fn one_food_on_two_seeds_draws_other_nuisances() {
    for food in ["carrot", "tomato", "bread"] {
        let (a, b) = (sim(food, 1, false), sim(food, 2, false));
        assert_all_differ(
            &a.nuisances(),
            &b.nuisances(),
            &format!("{food} on 1 and 2"),
        );
        let (fa, fb) = (a.food_state().expect("food"), b.food_state().expect("food"));
        assert!(fa.food.length != fb.food.length && fa.food.e_star != fb.food.e_star);
    }
}

/// The bytes of every field of an observation that a seed fixes.
fn observation_bytes(obs: &Observation, out: &mut Vec<u8>) {
    out.extend_from_slice(&obs.t.to_le_bytes());
    for a in &obs.arms {
        let p = a.pose.translation.vector;
        let r = a.pose.rotation.coords;
        for v in a
            .wrench
            .to_vector()
            .iter()
            .chain(&[a.wrench_t, p.x, p.y, p.z, r.x, r.y, r.z, r.w])
        {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    for v in &obs.audio.samples {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// One (seed, food) gives the same nuisances, the same instance and the same observations, cycle by
/// cycle, in two simulators.
#[test]
fn one_seed_and_food_repeat_nuisances_and_observations() {
    let run = |food: &str, seed| {
        let mut s = sim(food, seed, true);
        let (nuisances, instance) = (s.nuisances(), s.food_state().expect("food"));
        let mut cycles: Vec<Vec<u8>> = Vec::new();
        run_plan(&mut s, CutPlan::default(), 0.4, |_, obs| {
            let mut bytes = Vec::new();
            observation_bytes(obs, &mut bytes);
            cycles.push(bytes);
        })
        .expect("steps");
        (nuisances, instance, cycles)
    };
    for (food, seed) in [("carrot", 5), ("lemon", 6)] {
        let (n1, f1, c1) = run(food, seed);
        let (n2, f2, c2) = run(food, seed);
        assert_eq!(n1, n2, "{food} on {seed}: nuisances");
        assert_eq!(f1, f2, "{food} on {seed}: instance");
        assert!(c1.len() >= 300, "{} cycles", c1.len());
        assert_eq!(c1.len(), c2.len());
        for (i, (x, y)) in c1.iter().zip(&c2).enumerate() {
            assert!(x == y, "{food} on {seed}: cycle {i} differs");
        }
        // ...and another seed's observations differ from the first cycles on (the wrench bias).
        let (_, _, c3) = run(food, seed + 1);
        assert!(
            c1[1] != c3[1],
            "{food}: seeds {seed} and {} agree",
            seed + 1
        );
    }
}

/// A draw added to one food file changes that food's instance and nothing else the seed fixes.
#[test]
fn a_food_files_draws_do_not_shift_the_nuisances() {
    let text = std::fs::read_to_string(setup_path()).expect("setup");
    let foods = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../foods");
    let carrot = std::fs::read_to_string(foods.join("carrot.ron")).expect("carrot");
    let extra = carrot.replacen(
        "toughness: (300, 200, 429),",
        "toughness: (300, 200, 429),\n        rind_toughness: Some((300, 200, 400)),",
        1,
    );
    assert_ne!(extra, carrot);
    let dir = std::env::temp_dir().join(format!("sous-sim-extra-draw-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch");
    std::fs::write(dir.join("carrot.ron"), extra).expect("write");
    let mut setup = SimSetup::from_str(&text, &setup_path()).expect("the shipped setup");
    setup.foods_dir = dir.to_string_lossy().into_owned();
    let setup_dir = setup_path().parent().expect("folder").to_path_buf();
    for seed in [1, 2] {
        let options = SimOptions {
            seed,
            food: Some("carrot".into()),
            no_audio: true,
            ..Default::default()
        };
        let changed = SimBackend::new(setup.clone(), &setup_dir, &options).expect("builds");
        let shipped = sim("carrot", seed, false);
        assert_eq!(changed.nuisances(), shipped.nuisances(), "seed {seed}");
        let (a, b) = (
            changed.food_state().expect("food").food,
            shipped.food_state().expect("food").food,
        );
        // The same first draws; the added one shifts the later ones (friction comes after it).
        assert_eq!(
            (a.density, a.e_star, a.toughness),
            (b.density, b.e_star, b.toughness)
        );
        assert_ne!(a.friction, b.friction, "seed {seed}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Each episode lies on one of the setup's boards, its modes shifted within the setup's spread, and
/// the food lies shifted and turned within the placement's spread, its free end off the board's edge.
#[test]
fn boards_and_placements_vary_by_episode_within_their_spreads() {
    use sous_sim::setup::BoardMaterial;
    let mut seen = Vec::new();
    let mut shifts = Vec::new();
    for seed in 1..=24 {
        let s = sim("watermelon", seed, false);
        let setup = s.setup().clone();
        let n = s.nuisances();
        // The setup a backend keeps is the drawn board's; the shipped file names all three.
        let shipped = SimSetup::from_file(&setup_path()).expect("setup");
        let board = &shipped.board;
        let listed: Vec<_> = std::iter::once(board.surface())
            .chain(board.alternatives.iter().cloned())
            .collect();
        let own = listed
            .iter()
            .find(|b| b.material == n.board.material)
            .expect("one of the setup's boards");
        for (drawn, listed) in n.board.modes.iter().zip(&own.modes) {
            let r = drawn.hz / listed.hz;
            assert!((r - 1.0).abs() <= board.mode_spread + 1e-12, "{r}");
            assert_ne!(r, 1.0);
        }
        assert_eq!(setup.board.modes, n.board.modes);
        if !seen.contains(&n.board.material) {
            seen.push(n.board.material);
        }
        let [dx, dy, yaw] = n.food_pose;
        let fp = shipped.food_placement;
        assert!(dx <= fp.spread[0] && dy.abs() <= fp.spread[1], "{dx} {dy}");
        assert!(yaw.abs() <= fp.yaw_deg.to_radians(), "{yaw}");
        let f = s.food_state().expect("food").food;
        let edge = board.center[0] + board.size[0] / 2.0;
        assert!(
            f.x_max <= edge - 0.04 + 1e-12,
            "free end {} too near the edge",
            f.x_max
        );
        assert_eq!(f.y, fp.center[1] + dy);
        assert_eq!(f.yaw, yaw);
        shifts.push((dx, dy));
    }
    for m in [
        BoardMaterial::Hardwood,
        BoardMaterial::Hdpe,
        BoardMaterial::Bamboo,
    ] {
        assert!(seen.contains(&m), "{m:?} never drawn in 24 episodes");
    }
    shifts.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
    shifts.dedup();
    assert_eq!(shifts.len(), 24, "every episode puts the food elsewhere");
}

/// An instance draws every material value within its file's range, crispness, loss factor and
/// roughness included, and two seeds draw different ones.
#[test]
fn instances_vary_in_every_material_value() {
    let lib = FoodLibrary::new(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../foods"));
    let spec = lib.load("cucumber").expect("cucumber");
    let m = &spec.material;
    let within = |v: f64, r: sous_sim::food::Range| v >= r.1 - 1e-12 && v <= r.2 + 1e-12;
    let mut draws = Vec::new();
    for seed in 1..=8 {
        let f = sim("cucumber", seed, false)
            .food_state()
            .expect("food")
            .food;
        assert!(within(f.crispness, m.crispness), "{}", f.crispness);
        assert!(within(f.loss_factor, m.loss_factor), "{}", f.loss_factor);
        assert!(
            within(f.skin_roughness, m.skin_roughness),
            "{}",
            f.skin_roughness
        );
        assert!(within(f.toughness, m.toughness), "{}", f.toughness);
        draws.push([
            f.crispness,
            f.loss_factor,
            f.skin_roughness,
            f.toughness,
            f.e_star,
        ]);
    }
    for k in 0..5 {
        let (lo, hi) = draws.iter().fold((f64::MAX, f64::MIN), |(lo, hi), d| {
            (lo.min(d[k]), hi.max(d[k]))
        });
        // The literature's 20–30 % (cutting-physics.md §4): eight draws span well over 15 %.
        assert!(hi / lo > 1.15, "value {k} spans {lo}..{hi}");
    }
}

/// The body modes follow the physics: a stiffer flesh rings higher, the damping is half the loss
/// factor (a hollow shell's less), a long food adds its bending modes.
#[test]
fn body_modes_follow_stiffness_shape_and_hollowness() {
    let food = |name: &str| sim(name, 1, false).food_state().expect("food").food;
    let top = |m: &[sous_sim::setup::Mode]| m.iter().map(|m| m.hz).fold(0.0, f64::max);
    let (carrot, tomato, pepper) = (food("carrot"), food("tomato"), food("bell_pepper"));
    let (cm, tm, pm) = (
        carrot.body_modes(),
        tomato.body_modes(),
        pepper.body_modes(),
    );
    assert!(carrot.bar_speed > 2.0 * tomato.bar_speed);
    assert!(top(&cm) > 3.0 * top(&tm), "{cm:?} {tm:?}");
    // A carrot is long: two bending modes besides the three spheroidal ones; a tomato is round.
    assert_eq!((cm.len(), tm.len()), (5, 3));
    for (f, modes) in [(&carrot, &cm), (&tomato, &tm)] {
        assert!(
            modes
                .iter()
                .all(|m| (m.zeta - 0.5 * f.loss_factor).abs() < 1e-12)
        );
    }
    assert!(pm.iter().all(|m| m.zeta < 0.5 * pepper.loss_factor));
    // Twice the bar speed, every mode twice as high.
    let mut stiffer = carrot.clone();
    stiffer.bar_speed *= 2.0;
    for (a, b) in cm.iter().zip(stiffer.body_modes()) {
        assert!(
            (b.hz / a.hz - 2.0).abs() < 1e-9 || b.hz == 8000.0,
            "{a:?} {b:?}"
        );
    }
}
