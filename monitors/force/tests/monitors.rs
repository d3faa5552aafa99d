//! The force monitors on synthetic wrench streams: the baseline cancels the bias, a threshold posts
//! once per rising crossing, the sign and axis select what counts, and the gradient detector tells a
//! stiff strike from a slow push.

#![allow(
    clippy::unwrap_used,
    reason = "a test fails loudly, with its location, on an unexpected error"
)]

use sous_api::nalgebra::Vector3;
use sous_api::{
    ArmState, Backend, Blackboard, BuildContext, Factory, Monitor, MonitorContext, Observation,
    Package, Registrar,
};
use sous_framework::scripted::ScriptedBackend;
use sous_monitors_force::ForcePackage;
use std::path::Path;

struct Collect(Vec<(sous_api::NodeSpec, Factory)>);

impl Registrar for Collect {
    fn register(
        &mut self,
        spec: sous_api::NodeSpec,
        factory: Factory,
    ) -> Result<(), sous_api::RegisterError> {
        self.0.push((spec, factory));
        Ok(())
    }
}

fn build(name: &str, params: &str, bb: &mut Blackboard) -> Box<dyn Monitor> {
    let mut c = Collect(Vec::new());
    ForcePackage.register(&mut c).unwrap();
    let info = ScriptedBackend::bimanual().info().clone();
    let (_, factory) = c.0.into_iter().find(|(s, _)| s.name == name).unwrap();
    let Factory::Monitor(f) = factory else {
        panic!("{name} is not a monitor")
    };
    let mut ctx = BuildContext::new(&info, bb, Path::new("."), &[]);
    f(&format!("#![enable(implicit_some)]\n({params})"), &mut ctx).unwrap()
}

/// Feeds a wrench stream at 100 Hz (the force of each sample given by `force(t)`), cycling at 1 kHz,
/// and returns the times of the events posted.
fn feed(
    monitor: &mut dyn Monitor,
    bb: &mut Blackboard,
    seconds: f64,
    force: impl Fn(f64) -> Vector3<f64>,
) -> Vec<f64> {
    let mut obs = Observation {
        arms: vec![ArmState::default(), ArmState::default()],
        ..Default::default()
    };
    let n = (seconds * 1000.0).round() as usize;
    let mut next = 0.0;
    for k in 0..n {
        let t = k as f64 * 0.001;
        obs.t = t;
        if t + 1e-9 >= next {
            obs.arms[0].wrench.force = force(t);
            obs.arms[0].wrench_t = t;
            next += 0.01;
        }
        monitor.observe(&obs).unwrap();
        let mut ctx = MonitorContext {
            t,
            obs: &obs,
            blackboard: bb,
            source: 0,
        };
        monitor.update(&mut ctx).unwrap();
    }
    bb.events().iter().map(|e| e.t).collect()
}

const BIAS: Vector3<f64> = Vector3::new(1.4, -0.37, 1.72);

#[test]
fn a_threshold_posts_once_per_rising_crossing_relative_to_the_start() {
    let mut bb = Blackboard::new();
    let mut m = build(
        "force.threshold",
        r#"arm: "knife", axis: "z", sign: "positive", baseline: 0.05, above: 3.0, event: "contact_z", rearm: 0.5"#,
        &mut bb,
    );
    // The bias alone (1.72 N on z) never counts; 4 N more from 0.5 s to 1.0 s and again from 1.5 s does.
    let events = feed(m.as_mut(), &mut bb, 2.0, |t| {
        let on = (0.5..1.0).contains(&t) || t >= 1.5;
        BIAS + Vector3::new(0.0, 0.0, if on { 4.0 } else { 0.0 })
    });
    assert_eq!(events.len(), 2, "{events:?}");
    assert!(
        (events[0] - 0.5).abs() < 1e-9 && (events[1] - 1.5).abs() < 1e-9,
        "{events:?}"
    );
    assert_eq!(bb.event_name(bb.events()[0].kind), "contact_z");
}

#[test]
fn a_threshold_without_rearming_does_not_chatter_around_its_level() {
    let mut bb = Blackboard::new();
    let mut m = build(
        "force.threshold",
        r#"arm: "knife", axis: "z", sign: "any", baseline: 0.0, above: 3.0, event: "e", rearm: 0.5"#,
        &mut bb,
    );
    // Noise around 3 N, never below 1.5 N: one event.
    let events = feed(m.as_mut(), &mut bb, 1.0, |t| {
        let wobble = if (t * 100.0).round() as i64 % 2 == 0 {
            0.3
        } else {
            -0.3
        };
        Vector3::new(0.0, 0.0, if t > 0.2 { 3.0 + wobble } else { 0.0 })
    });
    assert_eq!(events.len(), 1, "{events:?}");
}

#[test]
fn sign_and_axis_choose_which_push_counts() {
    let down = |t: f64| BIAS + Vector3::new(0.0, 0.0, if t > 0.3 { -5.0 } else { 0.0 });
    let mut bb = Blackboard::new();
    let mut up_only = build(
        "force.threshold",
        r#"arm: "knife", axis: "z", sign: "positive", baseline: 0.05, above: 3.0, event: "e", rearm: 0.5"#,
        &mut bb,
    );
    assert!(feed(up_only.as_mut(), &mut bb, 1.0, down).is_empty());
    let mut bb = Blackboard::new();
    let mut down_only = build(
        "force.threshold",
        r#"arm: "knife", axis: "z", sign: "negative", baseline: 0.05, above: 3.0, event: "e", rearm: 0.5"#,
        &mut bb,
    );
    assert_eq!(feed(down_only.as_mut(), &mut bb, 1.0, down).len(), 1);
    // The magnitude sees a push on any axis; the x axis does not see one on z.
    let sideways = |t: f64| {
        BIAS + Vector3::new(
            0.0,
            if t > 0.3 { 2.5 } else { 0.0 },
            if t > 0.3 { 2.5 } else { 0.0 },
        )
    };
    let mut bb = Blackboard::new();
    let mut norm = build(
        "force.threshold",
        r#"arm: "knife", axis: "norm", sign: "any", baseline: 0.05, above: 3.0, event: "e", rearm: 0.5"#,
        &mut bb,
    );
    assert_eq!(feed(norm.as_mut(), &mut bb, 1.0, sideways).len(), 1);
    let mut bb = Blackboard::new();
    let mut x = build(
        "force.threshold",
        r#"arm: "knife", axis: "x", sign: "any", baseline: 0.05, above: 3.0, event: "e", rearm: 0.5"#,
        &mut bb,
    );
    assert!(feed(x.as_mut(), &mut bb, 1.0, sideways).is_empty());
}

#[test]
fn a_threshold_publishes_its_signal() {
    let mut bb = Blackboard::new();
    let mut m = build(
        "force.threshold",
        r#"arm: "knife", axis: "z", sign: "any", baseline: 0.05, above: 30.0, event: "e", rearm: 0.5, key: "fz""#,
        &mut bb,
    );
    feed(m.as_mut(), &mut bb, 0.5, |t| {
        BIAS + Vector3::new(0.0, 0.0, if t > 0.2 { 2.0 } else { 0.0 })
    });
    let v = bb.number(bb.key("fz").unwrap()).unwrap();
    assert!((v - 2.0).abs() < 1e-9, "{v}");
}

#[test]
fn the_gradient_detector_hears_a_strike_and_not_a_slow_push() {
    let gradient = r#"arm: "knife", axis: "z", sign: "positive", baseline: 0.05, slope: 150.0, window: 0.03, min_force: 5.0, holdoff: 0.2, event: "hit_board""#;
    // Cutting: the force climbs 20 N/s to 15 N and stays there.
    let mut bb = Blackboard::new();
    let mut m = build("force.gradient", gradient, &mut bb);
    let slow = feed(m.as_mut(), &mut bb, 2.0, |t| {
        BIAS + Vector3::new(0.0, 0.0, (20.0 * (t - 0.2).max(0.0)).min(15.0))
    });
    assert!(slow.is_empty(), "{slow:?}");
    // A strike: 12 N within 30 ms at 1.0 s, after 4 N of steady cutting.
    let mut bb = Blackboard::new();
    let mut m = build("force.gradient", gradient, &mut bb);
    let strike = feed(m.as_mut(), &mut bb, 2.0, |t| {
        let f = if t < 1.0 {
            4.0
        } else {
            4.0 + (400.0 * (t - 1.0)).min(12.0)
        };
        BIAS + Vector3::new(0.0, 0.0, f)
    });
    assert_eq!(strike.len(), 1, "{strike:?}");
    assert!(strike[0] > 1.0 && strike[0] < 1.05, "{strike:?}");
}

#[test]
fn the_gradient_detector_waits_out_its_holdoff_between_events() {
    let mut bb = Blackboard::new();
    let mut m = build(
        "force.gradient",
        r#"arm: "knife", axis: "norm", sign: "any", baseline: 0.0, slope: 100.0, window: 0.02, min_force: 1.0, holdoff: 0.5, event: "e""#,
        &mut bb,
    );
    // A saw-tooth: 10 N climbs at 1000 N/s every 0.1 s; with a 0.5 s holdoff, one event per 0.5 s.
    let events = feed(m.as_mut(), &mut bb, 1.2, |t| {
        let phase = t % 0.1;
        Vector3::new(
            0.0,
            0.0,
            if t < 0.05 {
                0.0
            } else {
                (1000.0 * phase).min(10.0)
            },
        )
    });
    assert!(events.len() == 3 || events.len() == 2, "{events:?}");
    for w in events.windows(2) {
        assert!(w[1] - w[0] >= 0.5 - 1e-9, "{events:?}");
    }
}

#[test]
fn the_package_registers_both_monitors() {
    let mut c = Collect(Vec::new());
    ForcePackage.register(&mut c).unwrap();
    let names: Vec<&str> = c.0.iter().map(|(s, _)| s.name.as_str()).collect();
    assert_eq!(names, ["force.threshold", "force.gradient"]);
    assert_eq!(ForcePackage.id(), "sous.force");
}
