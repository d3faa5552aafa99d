//! Physics sanity per food: cut forces in the published order of magnitude, stalls on uncuttable
//! foods, tofu cut straight down, slice thickness on a cucumber.

mod common;

use common::{push_cut, push_cut_at, sim};
use sous_api::{ArmCommand, Backend, ContactState, Observation};
use sous_food::{FoodFile, Shape};
use sous_sim::scripted::{CutPlan, run_plan};

/// Peak knife–food force of a straight push cut (2000 N/m, setpoint up to 3 cm ahead: a 60 N budget)
/// against reference/cutting-physics.md: tomato initiation 8–12 N, push cuts of firm produce 10–40 N,
/// potato ≈ 20–25 N, tofu almost nothing.
///
/// Not every instance is cut by a straight push: about one banana in five (soft flesh under a tough
/// skin, seeds 2 and 6 among the first ten) is squashed to the board without its skin rupturing, and a
/// straight push never cuts it (a slicing stroke does). The seeds here are instances a push cuts;
/// the force range is what this test checks.
#[test]
fn push_cut_forces_are_in_the_published_range() {
    let cases: [(&str, f64, f64); 8] = [
        ("tofu", 0.3, 8.0),
        ("tomato", 5.0, 30.0),
        ("banana", 5.0, 40.0),
        ("cucumber", 10.0, 40.0),
        ("zucchini", 10.0, 40.0),
        ("carrot", 5.0, 45.0),
        ("apple", 10.0, 60.0),
        ("potato", 10.0, 60.0),
    ];
    for (food, lo, hi) in cases {
        for seed in [1, 3] {
            let r = push_cut(food, seed, 2000.0, 0.03, 0.0, 10.0);
            eprintln!(
                "{food:>9} seed {seed}: peak {:5.1} N, slices {:?}",
                r.peak_force, r.slices
            );
            assert_eq!(
                r.slices.len(),
                1,
                "{food} (seed {seed}) was not cut through: {r:?}"
            );
            assert!(
                r.peak_force >= lo && r.peak_force <= hi,
                "{food} (seed {seed}): peak {} N not in [{lo}, {hi}]",
                r.peak_force
            );
        }
    }
}

/// Corn, spaghetti squash and a frozen lemon stall on top under the default impedance: no slice, the
/// knife never reaches the board, and the force stays at what the impedance can give, below a 40 N
/// safety limit.
#[test]
fn uncuttable_foods_stall_below_the_safety_force() {
    for food in ["corn", "spaghetti_squash", "lemon_frozen"] {
        // Well inside the food, where its top is nearly flat (near a round end the knife slips off).
        let r = push_cut_at(food, 5, 600.0, 0.04, 0.015, 6.0, Some(0.03));
        eprintln!(
            "{food}: peak {:.1} N, lowest knife {:.3} m over the board at {:.3}",
            r.peak_force, r.min_knife_z, r.board_top
        );
        assert!(r.slices.is_empty(), "{food} was cut: {r:?}");
        assert!(r.peak_force < 40.0, "{food}: {} N", r.peak_force);
        assert!(
            r.peak_force > 10.0,
            "{food}: the knife did not press ({} N)",
            r.peak_force
        );
        assert!(
            r.min_knife_z > r.board_top + 0.02,
            "{food}: the knife went through"
        );
    }
}

/// Tofu is cut by moving straight down with a light setpoint lead, and barely resists.
#[test]
fn tofu_cuts_straight_down() {
    let r = push_cut("tofu", 9, 600.0, 0.01, 0.0, 6.0);
    assert_eq!(r.slices.len(), 1, "{r:?}");
    assert!(r.peak_force < 6.0, "{r:?}");
    // A cucumber under the same light push does not come apart.
    let c = push_cut("cucumber", 9, 600.0, 0.01, 0.0, 6.0);
    assert!(c.slices.is_empty(), "{c:?}");
}

/// Sawing lowers the downward force needed (slice–push ratio): the same cucumber cut with the same
/// impedance needs less peak force when the knife saws.
#[test]
fn sawing_lowers_the_force_needed() {
    let push = push_cut("cucumber", 4, 1500.0, 0.03, 0.0, 10.0);
    let saw = push_cut("cucumber", 4, 1500.0, 0.03, 0.02, 10.0);
    eprintln!(
        "downward force: push {:.1} N, saw {:.1} N",
        push.peak_down, saw.peak_down
    );
    assert_eq!(saw.slices.len(), 1);
    assert!(
        saw.peak_down < push.peak_down * 0.8,
        "push {push:?} saw {saw:?}"
    );
}

/// Slices cut off a cucumber with the default sawing plan are within 1 mm of the commanded 10 mm, and
/// the food gets shorter by what was cut.
#[test]
fn cucumber_slice_thickness_within_a_millimetre() {
    let mut s = sim("cucumber", 11, false);
    let before = s.food_state().expect("food").food;
    let plan = CutPlan {
        thickness: 0.01,
        slices: 3,
        ..CutPlan::default()
    };
    run_plan(&mut s, plan, 60.0, |_, _| {}).expect("steps");
    let gt = s.ground_truth().expect("gt");
    let after = s.food_state().expect("food").food;
    eprintln!("slices {:?}", gt.slices);
    assert_eq!(gt.slices.len(), 3);
    for t in &gt.slices {
        assert!((t - 0.01).abs() < 1e-3, "slice {t} m");
    }
    let cut: f64 = gt.slices.iter().sum();
    assert!(((before.x_max - after.x_max) - cut).abs() < 1e-3);
}

/// The impedance law holds the arm still at its own pose, and a stiffer setpoint tracks closer.
#[test]
fn arms_hold_and_track_under_impedance() {
    let mut s = sim("cucumber", 2, false);
    let mut obs = Observation::default();
    s.observe(&mut obs).expect("observe");
    let start: Vec<_> = obs.arms.iter().map(|a| a.pose).collect();
    let hold: Vec<ArmCommand> = start.iter().map(|p| ArmCommand::hold(*p)).collect();
    for _ in 0..500 {
        s.step(&hold).expect("step");
    }
    s.observe(&mut obs).expect("observe");
    for (a, p) in obs.arms.iter().zip(&start) {
        assert!((a.pose.translation.vector - p.translation.vector).norm() < 1e-6);
    }
    // Step 5 cm in +x; after 2 s the tool is there (critically damped, 600 N/m, 1.5 kg: τ ≈ 50 ms).
    let mut target = start[0];
    target.translation.vector.x += 0.05;
    let mut cmds = hold.clone();
    cmds[0] = ArmCommand::hold(target);
    for _ in 0..2000 {
        s.step(&cmds).expect("step");
    }
    s.observe(&mut obs).expect("observe");
    assert!((obs.arms[0].pose.translation.vector - target.translation.vector).norm() < 1e-3);
    assert_eq!(
        s.ground_truth().map(|g| g.contact),
        Some(ContactState::InAir)
    );
}

/// A target beyond the arm's reach leaves the tool short of it with its joints within the URDF limits.
#[test]
fn unreachable_targets_respect_joint_limits() {
    let mut s = sim("cucumber", 2, false);
    let mut obs = Observation::default();
    s.observe(&mut obs).expect("observe");
    let mut far = obs.arms[0].pose;
    far.translation.vector.y += 1.5;
    let mut cmds: Vec<ArmCommand> = obs.arms.iter().map(|a| ArmCommand::hold(a.pose)).collect();
    cmds[0] = ArmCommand::hold(far);
    for _ in 0..3000 {
        s.step(&cmds).expect("step");
    }
    s.observe(&mut obs).expect("observe");
    let base = s.info().arms[0].base.translation.vector;
    let reach = (obs.arms[0].pose.translation.vector - base).norm();
    assert!(reach < 1.2, "reach {reach}");
    let lower = [
        -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
    ];
    let upper = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973];
    for i in 0..7 {
        assert!(obs.arms[0].q[i] >= lower[i] - 1e-9 && obs.arms[0].q[i] <= upper[i] + 1e-9);
        assert!(obs.arms[0].dq[i].abs() <= 2.61 + 1e-9);
    }
}

/// The tongs press and hold the food.
#[test]
fn tongs_press_and_hold_the_food() {
    let mut s = sim("zucchini", 3, false);
    let mut held = false;
    run_plan(
        &mut s,
        CutPlan {
            slices: 1,
            ..CutPlan::default()
        },
        4.0,
        |sim, _| held |= sim.food_held(),
    )
    .expect("steps");
    assert!(held);
}

/// Pressing on the sloped, tough top near a watermelon wedge's end makes the knife slip towards the
/// end instead of cutting (the paper's slip event), labelled as scraping the object.
#[test]
fn knife_slips_on_a_sloped_tough_skin() {
    let mut s = sim("watermelon", 4, false);
    let st = s.food_state().expect("food");
    let x0 = st.food.x_max - 0.03;
    let top = st.board_top + st.food.section(x0).expect("section").top();
    let slope = st.food.top_slope(x0);
    assert!(
        slope < -0.5,
        "the wedge's end should be steep there: {slope}"
    );
    let mut obs = Observation::default();
    s.observe(&mut obs).expect("observe");
    let rot = obs.arms[0].pose.rotation;
    let holds: Vec<ArmCommand> = obs.arms.iter().map(|a| ArmCommand::hold(a.pose)).collect();
    let start = obs.arms[0].pose.translation.vector;
    let above = nalgebra::Vector3::new(x0, st.food.y, top + 0.02);
    let mut scraped = false;
    let mut x_contact = None;
    while s.now() < 5.0 {
        let t = s.now();
        let p = if t < 2.0 {
            start + (above - start) * (t / 2.0)
        } else {
            above - nalgebra::Vector3::new(0.0, 0.0, 0.02 * (t - 2.0)).map(|v| v.min(0.04))
        };
        let mut cmds = holds.clone();
        cmds[0] = ArmCommand::hold(nalgebra::Isometry3::from_parts(p.into(), rot));
        // Compliant across the blade, as when a knife is lowered gently.
        cmds[0].stiffness[0] = 150.0;
        s.step(&cmds).expect("step");
        s.observe(&mut obs).expect("observe");
        let gt = s.ground_truth().expect("gt");
        if gt.contact == ContactState::ScrapingObject {
            scraped = true;
        }
        if gt.contact != ContactState::InAir && x_contact.is_none() {
            x_contact = Some(obs.arms[0].pose.translation.x);
        }
    }
    let x_end = obs.arms[0].pose.translation.x;
    let x_first = x_contact.expect("the knife touched the wedge");
    eprintln!("knife x at first contact {x_first:.4}, after pressing {x_end:.4}");
    assert!(scraped, "no slip was labelled");
    assert!(
        x_end > x_first + 0.003,
        "the knife did not slide towards the end"
    );
    assert!(s.ground_truth().expect("gt").slices.is_empty());
}

/// The wrench estimate sees a press on the board (through its bias), and is noisier when the tool moves.
#[test]
fn wrench_estimate_reads_contact_bias_and_motion_noise() {
    let mut s = sim("cucumber", 8, false);
    let mut obs = Observation::default();
    s.observe(&mut obs).expect("observe");
    let rot = obs.arms[0].pose.rotation;
    let holds: Vec<ArmCommand> = obs.arms.iter().map(|a| ArmCommand::hold(a.pose)).collect();
    let start = obs.arms[0].pose.translation.vector;
    let spot = nalgebra::Vector3::new(0.35, -0.05, 0.04);
    let mut rest = Vec::new();
    let mut moving = Vec::new();
    let mut pressed = Vec::new();
    let mut true_press = Vec::new();
    let mut last_t = f64::NEG_INFINITY;
    while s.now() < 8.0 {
        let t = s.now();
        let p = if t < 1.0 {
            start
        } else if t < 3.0 {
            // A fast sweep in air, 0.2 m/s along y.
            start
                + nalgebra::Vector3::new(
                    0.0,
                    0.06 * (std::f64::consts::PI * 2.0 * 0.5 * (t - 1.0)).sin(),
                    0.0,
                )
        } else if t < 5.0 {
            start + (spot - start) * ((t - 3.0) / 2.0)
        } else {
            // 600 N/m, 1.67 cm below the board top: about 10 N on the board.
            nalgebra::Vector3::new(spot.x, spot.y, 0.02 - 0.0167)
        };
        let mut cmds = holds.clone();
        cmds[0] = ArmCommand::hold(nalgebra::Isometry3::from_parts(p.into(), rot));
        s.step(&cmds).expect("step");
        s.observe(&mut obs).expect("observe");
        let w = &obs.arms[0];
        if w.wrench_t == last_t {
            continue;
        }
        last_t = w.wrench_t;
        let fz = w.wrench.force.z;
        if t > 0.2 && t < 1.0 {
            rest.push(fz);
        } else if t > 1.5 && t < 3.0 {
            moving.push(w.wrench.force.y);
        } else if t > 6.5 {
            pressed.push(fz);
            true_press.push(s.true_contact_force(0).expect("force").z);
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let sd = |v: &[f64]| {
        let m = mean(v);
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
    };
    let bias = mean(&rest);
    eprintln!(
        "bias {bias:.2} N, rest sd {:.3} N, press {:.2} N (true {:.2}), moving sd {:.3}",
        sd(&rest),
        mean(&pressed),
        mean(&true_press),
        sd(&moving)
    );
    assert!(sd(&rest) < 0.2 && sd(&rest) > 0.005);
    assert!(
        (mean(&true_press) - 10.0).abs() < 1.5,
        "true press {}",
        mean(&true_press)
    );
    // What the estimate reads on the board is the press plus a bias of a few newtons.
    assert!((mean(&pressed) - mean(&true_press)).abs() < 6.0);
    assert!(sd(&moving) > 2.0 * sd(&rest));
}

/// Soft hits on citrus raise the force slowly (the paper's hit-object/in-air confusion); a hard food
/// stops the knife within a few milliseconds.
#[test]
fn citrus_hits_raise_the_force_slowly() {
    let rise = |food: &str| -> f64 {
        let mut s = sim(food, 6, false);
        let st = s.food_state().expect("food");
        let top = st.board_top + st.food.section(st.food.x_center).expect("section").top();
        let mut obs = Observation::default();
        s.observe(&mut obs).expect("observe");
        let rot = obs.arms[0].pose.rotation;
        let holds: Vec<ArmCommand> = obs.arms.iter().map(|a| ArmCommand::hold(a.pose)).collect();
        let start = obs.arms[0].pose.translation.vector;
        let above = nalgebra::Vector3::new(st.food.x_center, st.food.y, top + 0.01);
        let (mut t_touch, mut t_5n) = (None, None);
        while s.now() < 4.0 && t_5n.is_none() {
            let t = s.now();
            let p = if t < 2.0 {
                start + (above - start) * (t / 2.0)
            } else {
                above - nalgebra::Vector3::new(0.0, 0.0, 0.03 * (t - 2.0))
            };
            let mut cmds = holds.clone();
            cmds[0] = ArmCommand::hold(nalgebra::Isometry3::from_parts(p.into(), rot));
            cmds[0].stiffness[2] = 3000.0;
            s.step(&cmds).expect("step");
            let f = s.knife_report().food_normal;
            if f > 0.05 && t_touch.is_none() {
                t_touch = Some(s.now());
            }
            if f > 5.0 {
                t_5n = Some(s.now());
            }
        }
        t_5n.expect("5 N reached") - t_touch.expect("touched")
    };
    let lemon = rise("lemon");
    let orange = rise("orange");
    let frozen = rise("lemon_frozen");
    let corn = rise("corn");
    eprintln!(
        "time from touch to 5 N at 30 mm/s: lemon {lemon:.3} s, orange {orange:.3} s, frozen lemon {frozen:.3} s, corn {corn:.3} s"
    );
    assert!(lemon > 0.05 && orange > 0.05);
    assert!(frozen < 0.01 && corn < 0.01);
}

/// Pushing the food's end with the blade (the localisation move) slides a food nobody holds along the
/// board, and leaves a held one in place.
#[test]
fn unheld_food_slides_held_food_stays() {
    let push = |hold: bool| -> f64 {
        let mut s = sim("cucumber", 12, false);
        let st = s.food_state().expect("food");
        let x_end = st.food.x_max;
        let z = st.board_top + 0.01;
        let mut obs = Observation::default();
        s.observe(&mut obs).expect("observe");
        let krot = obs.arms[0].pose.rotation;
        let trot = obs.arms[1].pose.rotation;
        let kstart = obs.arms[0].pose.translation.vector;
        let tstart = obs.arms[1].pose.translation.vector;
        let beside = nalgebra::Vector3::new(x_end + 0.02, st.food.y, z);
        let grip = nalgebra::Vector3::new(st.food.x_min + 0.05, st.food.y, st.board_top + 0.02);
        while s.now() < 6.0 {
            let t = s.now();
            let kp = if t < 2.5 {
                kstart + (beside - kstart) * (t / 2.5).min(1.0)
            } else {
                beside - nalgebra::Vector3::new(0.02 * (t - 2.5), 0.0, 0.0)
            };
            let tp = if hold {
                tstart + (grip - tstart) * (t / 2.0).min(1.0)
            } else {
                tstart
            };
            let mut k = ArmCommand::hold(nalgebra::Isometry3::from_parts(kp.into(), krot));
            k.stiffness[0] = 600.0;
            let mut tc = ArmCommand::hold(nalgebra::Isometry3::from_parts(tp.into(), trot));
            tc.gripper = Some(sous_api::GripperCommand {
                width: 0.0,
                force: 10.0,
            });
            s.step(&[k, tc]).expect("step");
        }
        s.food_state().expect("food").food.x_max - x_end
    };
    let free = push(false);
    let held = push(true);
    eprintln!("cut end moved {free:.4} m unheld, {held:.4} m held");
    assert!(free < -0.02, "the unheld food did not slide: {free}");
    assert!(held.abs() < 1e-6, "the held food moved: {held}");
}

/// A watermelon's tough rind needs lateral motion: a straight push within the arm's budget does not
/// open it, sawing does (the paper: watermelon wants a large horizontal, small vertical motion).
#[test]
fn watermelon_needs_sawing() {
    let push = push_cut_at("watermelon", 3, 1500.0, 0.03, 0.0, 6.0, Some(0.06));
    let saw = push_cut_at("watermelon", 3, 1500.0, 0.03, 0.03, 20.0, Some(0.06));
    eprintln!("push {push:?}\nsaw {saw:?}");
    assert!(push.slices.is_empty());
    assert_eq!(saw.slices.len(), 1);
}

/// A knife resting on a frozen lemon's round end, pushed towards the tip by the slope, keeps the top
/// under its edge until it slides off: the contact has no gap at the end face where the edge could sink
/// in and strike the ice again (without that, this press measured period-mean strikes up to 420 N, in
/// the cut tree 150 N every 12 ms, while the command asked for about 10 N).
#[test]
fn a_knife_pressing_at_a_round_end_does_not_hammer() {
    let mut s = sim("lemon_frozen", 2, false);
    let st = s.food_state().expect("food");
    let ki = s.knife_arm();
    let x_press = st.food.x_max - 0.0015;
    let top = st.board_top + st.food.section(x_press).expect("section").top();
    let mut obs = Observation::default();
    s.observe(&mut obs).expect("observe");
    let rot = obs.arms[ki].pose.rotation;
    let holds: Vec<ArmCommand> = obs.arms.iter().map(|a| ArmCommand::hold(a.pose)).collect();
    let start = obs.arms[ki].pose.translation.vector;
    let above = nalgebra::Vector3::new(x_press, st.food.y, top + 0.01);
    let mut peak: f64 = 0.0;
    let mut touched = false;
    while s.now() < 6.0 {
        let t = s.now();
        let mut p = if t < 2.0 {
            start + (above - start) * (t / 2.0)
        } else {
            // Down at 1 cm/s to 15 mm below the top, sawing slowly across.
            let mut p = above;
            p.z -= (0.01 * (t - 2.0)).min(0.025);
            p.y += 0.02 * (std::f64::consts::PI * (t - 2.0) / 2.0).sin();
            p
        };
        p.x = p.x.min(x_press);
        let mut cmds = holds.clone();
        cmds[ki] = ArmCommand::hold(nalgebra::Isometry3::from_parts(p.into(), rot));
        cmds[ki].stiffness[0] = 2000.0;
        cmds[ki].stiffness[1] = 2000.0;
        cmds[ki].stiffness[2] = 600.0;
        s.step(&cmds).expect("step");
        s.observe(&mut obs).expect("observe");
        let f = s.true_contact_force(ki).unwrap_or_default().norm();
        touched |= f > 3.0;
        peak = peak.max(f);
    }
    eprintln!("peak period-mean contact force {peak:.1} N");
    assert!(touched, "the knife never pressed on the lemon");
    assert!(peak < 30.0, "the knife struck the lemon: {peak:.1} N");
}

/// The `cuttable` label of every food file agrees with its material: the skin of a cuttable food opens
/// within the arm's force budget in every draw of its ranges, even with the bluntest knife and no help
/// from sawing beyond the model's cap (ξ = 3); an uncuttable food's skin needs more than the budget in
/// every draw, even with the sharpest knife and the most sawing. The physics never reads the label.
#[test]
fn the_cuttable_label_follows_from_the_material() {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../foods");
    let setup = sous_sim::SimSetup::from_file(&common::setup_path()).expect("setup");
    let budget = setup.safety.max_force;
    let [bsi_lo, bsi_hi] = setup.knife.sharpness_bsi;
    // g(ξ) at the model's cap ξ = 3 (robots/sim/src/cutting.rs).
    let g_saw = 1.0 / (1.0 + 9.0);
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).expect("foods/") {
        let path = entry.expect("entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("ron") {
            continue;
        }
        let food = FoodFile::from_file(&path).expect("food file");
        let m = &food.material;
        // Width (mm) of the narrowest cross-section a 5 mm slice can start on, of the widest one, and
        // whether the sections are rectangles.
        let (w_lo, w_hi, block) = match food.shape {
            Shape::Cylinder { diameter, .. } => (diameter.1, diameter.2, false),
            Shape::Cone {
                base_diameter,
                tip_diameter,
                ..
            } => (tip_diameter.1, base_diameter.2, false),
            Shape::Block { width, .. } => (width.1, width.2, true),
            Shape::Ellipsoid { length, width, .. } => {
                let a = length.1 / 2.0;
                (
                    width.1 * (1.0 - ((a - 5.0) / a).powi(2)).sqrt(),
                    width.2,
                    false,
                )
            }
        };
        let chord = |w_mm: f64, t_mm: f64| -> f64 {
            let (r, t) = (w_mm / 2.0 / 1000.0, t_mm / 1000.0);
            if block {
                2.0 * r
            } else {
                2.0 * (2.0 * r * t - t * t).max(0.0).sqrt()
            }
        };
        // Newtons to open the skin: the easiest draw with the sharpest knife and most sawing, and the
        // hardest draw with the bluntest knife and no more than that sawing.
        let easiest = bsi_lo * m.skin_toughness.1 * chord(w_lo, m.skin_thickness.1) * g_saw;
        let hardest = bsi_hi * m.skin_toughness.2 * chord(w_hi, m.skin_thickness.2) * g_saw;
        eprintln!(
            "{:>16}: skin opens at {easiest:7.1}…{hardest:7.1} N, budget {budget} N, labelled {}",
            food.name,
            if food.cuttable {
                "cuttable"
            } else {
                "uncuttable"
            }
        );
        if food.cuttable {
            assert!(
                hardest < budget,
                "{}: labelled cuttable, but its skin can need {hardest:.1} N",
                food.name
            );
        } else {
            assert!(
                easiest > budget,
                "{}: labelled uncuttable, but its skin can open at {easiest:.1} N",
                food.name
            );
        }
        checked += 1;
    }
    assert!(checked >= 20, "only {checked} food files found");
}
