//! Tick semantics through the framework's full path: start on first tick, halting in the cycle of
//! pre-emption, retry, repeat, timeout, reactive re-checks, parallel policies, subtrees and overrides.

use crate::support::{count, step_tree, tree_with_root};
use sous_framework::engine::TransitionKind;
use sous_framework::executor::RunStatus;

#[test]
fn start_is_called_on_the_first_tick_only() {
    let s = step_tree(
        &tree_with_root(
            r#"Sequence([Skill("probe", (name: "a", ticks: 3)), Skill("probe", (name: "b"))])"#,
        ),
        &[],
        10,
    );
    assert_eq!(
        s.log,
        ["start:a", "tick:a", "tick:a", "tick:a", "start:b", "tick:b"]
    );
    assert_eq!(s.status, RunStatus::Success);
    // a runs cycles 1-3, and b starts and finishes in cycle 3 too.
    assert_eq!(s.ends.len(), 3);
}

#[test]
fn a_race_won_by_its_condition_halts_the_running_skill_once_in_the_same_cycle() {
    let text = r#"Tree(
        requires: ["test"],
        monitors: [Monitor("post_at", (event: "go", at: 0.0045))],
        root: Until(Skill("probe", (name: "a", ticks: 1000, moves: true)), Condition("event", (is: "go"))),
    )"#;
    let s = step_tree(text, &[], 100);
    assert_eq!(s.status, RunStatus::Success);
    assert_eq!(count(&s.log, "halt:a"), 1, "{:?}", s.log);
    // The event is posted in the cycle at t = 5 ms (the sixth); the skill is halted in that cycle,
    // and was ticked in every cycle before it.
    let last = s.transitions.len() - 1;
    assert_eq!(last, 5);
    assert!(
        s.transitions[last].contains(&(0, TransitionKind::Halted)),
        "{:?}",
        s.transitions[last]
    );
    assert_eq!(count(&s.log, "tick:a"), 5);
    // Halted, the knife holds still exactly where it was measured in that cycle.
    let (cmd, pose) = s.knife[last];
    assert_eq!(cmd.target, pose);
    assert_eq!(cmd.feedforward, sous_api::Wrench::zeros());
}

#[test]
fn an_event_condition_with_within_counts_only_recent_events() {
    // "go" is posted at 5 ms; the condition is first checked after 20 cycles (20 ms).
    let tree = |within: f64| {
        format!(
            r#"Tree(
                requires: ["test"],
                monitors: [Monitor("post_at", (event: "go", at: 0.0045))],
                root: Sequence([Skill("probe", (name: "a", ticks: 20)), Condition("event", (is: "go", within: {within}))]),
            )"#
        )
    };
    assert_eq!(step_tree(&tree(0.05), &[], 100).status, RunStatus::Success);
    assert_eq!(step_tree(&tree(0.01), &[], 100).status, RunStatus::Failure);
}

#[test]
fn a_parallel_race_halts_the_loser_in_the_winners_cycle() {
    let s = step_tree(
        &tree_with_root(
            r#"Parallel(Race, [Skill("probe", (name: "slow", ticks: 100)), Skill("probe", (name: "fast", ticks: 4))])"#,
        ),
        &[],
        50,
    );
    assert_eq!(s.status, RunStatus::Success);
    assert_eq!(s.ends.len(), 4);
    assert_eq!(count(&s.log, "halt:slow"), 1);
    assert_eq!(count(&s.log, "halt:fast"), 0);
    assert!(
        s.transitions[3]
            .iter()
            .any(|(l, k)| *l == 0 && *k == TransitionKind::Halted)
    );
}

#[test]
fn parallel_all_fails_at_the_first_failure_and_any_succeeds_at_the_first_success() {
    let all = step_tree(
        &tree_with_root(
            r#"Parallel(All, [Skill("probe", (name: "a", ticks: 9)), Skill("probe", (name: "b", ticks: 3, succeed: false))])"#,
        ),
        &[],
        50,
    );
    assert_eq!(all.status, RunStatus::Failure);
    assert_eq!(all.ends.len(), 3);
    assert_eq!(count(&all.log, "halt:a"), 1);
    let any = step_tree(
        &tree_with_root(
            r#"Parallel(Any, [Skill("probe", (name: "a", ticks: 2, succeed: false)), Skill("probe", (name: "b", ticks: 5))])"#,
        ),
        &[],
        50,
    );
    assert_eq!(any.status, RunStatus::Success);
    assert_eq!(any.ends.len(), 5);
    assert_eq!(count(&any.log, "halt:a") + count(&any.log, "halt:b"), 0);
}

#[test]
fn retry_restarts_a_failed_child_up_to_its_attempts() {
    let ok = step_tree(
        &tree_with_root(r#"Retry(3, Skill("probe", (name: "a", fail_first: 2)))"#),
        &[],
        10,
    );
    assert_eq!(ok.status, RunStatus::Success);
    assert_eq!(count(&ok.log, "start:a"), 3);
    // Instant attempts follow each other within one cycle.
    assert_eq!(ok.ends.len(), 1);
    let ko = step_tree(
        &tree_with_root(r#"Retry(2, Skill("probe", (name: "a", fail_first: 2, ticks: 2)))"#),
        &[],
        10,
    );
    assert_eq!(ko.status, RunStatus::Failure);
    assert_eq!(count(&ko.log, "start:a"), 2);
    // The second attempt starts in the cycle the first failed.
    assert_eq!(ko.ends.len(), 3);
}

#[test]
fn repeat_runs_its_body_the_given_number_of_times_and_stops_at_a_failure() {
    let s = step_tree(
        &tree_with_root(r#"Repeat(3, Skill("probe", (name: "a", ticks: 2)))"#),
        &[],
        20,
    );
    assert_eq!(s.status, RunStatus::Success);
    assert_eq!(count(&s.log, "start:a"), 3);
    assert_eq!(count(&s.log, "tick:a"), 6);
    // The next repetition starts in the cycle the previous one ended: 2 + 1 + 1 cycles.
    assert_eq!(s.ends.len(), 4);
    let f = step_tree(
        &tree_with_root(r#"Repeat(5, Skill("probe", (name: "a", fail_first: 2)))"#),
        &[],
        20,
    );
    assert_eq!(f.status, RunStatus::Failure);
    assert_eq!(count(&f.log, "start:a"), 1);
}

#[test]
fn repeat_without_a_count_does_one_pass_per_cycle() {
    let s = step_tree(
        &tree_with_root(r#"Repeat(Skill("probe", (name: "a")))"#),
        &[],
        7,
    );
    assert_eq!(s.status, RunStatus::TimeLimit);
    assert_eq!(count(&s.log, "start:a"), 7);
}

#[test]
fn timeout_halts_its_child_and_fails_when_time_is_up() {
    let s = step_tree(
        &tree_with_root(r#"Timeout(0.005, Sequence([Skill("probe", (name: "a", ticks: 100))]))"#),
        &[],
        50,
    );
    assert_eq!(s.status, RunStatus::Failure);
    // Ticked at t = 0..4 ms; at 5 ms the time is up and the skill is halted without a sixth tick.
    assert_eq!(count(&s.log, "tick:a"), 5);
    assert_eq!(count(&s.log, "halt:a"), 1);
    assert_eq!(s.ends.len(), 6);
}

#[test]
fn wait_takes_its_time_in_cycles() {
    let s = step_tree(
        &tree_with_root(r#"Sequence([Wait(0.003), Skill("probe", (name: "a"))])"#),
        &[],
        10,
    );
    assert_eq!(s.status, RunStatus::Success);
    assert_eq!(s.ends.len(), 4);
}

#[test]
fn a_reactive_sequence_halts_its_running_child_when_a_guard_fails() {
    let text = r#"Tree(
        requires: ["test"],
        monitors: [Monitor("post_at", (event: "stop", at: 0.003))],
        root: ReactiveSequence([Invert(Condition("event", (is: "stop"))), Skill("probe", (name: "a", ticks: 100))]),
    )"#;
    let s = step_tree(text, &[], 50);
    assert_eq!(s.status, RunStatus::Failure);
    assert_eq!(count(&s.log, "tick:a"), 3);
    assert_eq!(count(&s.log, "halt:a"), 1);
    assert_eq!(s.ends.len(), 4);
}

#[test]
fn a_fallback_tries_the_next_child_after_a_failure() {
    let s = step_tree(
        &tree_with_root(
            r#"Fallback([Skill("probe", (name: "a", ticks: 2, succeed: false)), ForceFailure(Skill("probe", (name: "b"))), Skill("probe", (name: "c"))])"#,
        ),
        &[],
        10,
    );
    assert_eq!(s.status, RunStatus::Success);
    assert_eq!(
        s.log,
        [
            "start:a", "tick:a", "tick:a", "start:b", "tick:b", "start:c", "tick:c"
        ]
    );
}

#[test]
fn blackboard_set_and_compare() {
    let s = step_tree(
        &tree_with_root(
            r#"Sequence([Set("slices", 2), Condition(key: "slices", ge: 2), Invert(Condition(key: "slices", lt: 1.5)), Skill("probe", (name: "a"))])"#,
        ),
        &[],
        10,
    );
    assert_eq!(s.status, RunStatus::Success);
    assert_eq!(s.log, ["start:a", "tick:a"]);
}

#[test]
fn subtree_parameters_are_remapped_and_tree_parameters_overridden() {
    let text = r#"Tree(
        requires: ["test"],
        params: { "n": 2, "who": "outer" },
        subtrees: {
            "twice": Subtree(params: { "k": 1, "label": "x" }, root: Repeat("$k", Skill("probe", (name: "$label")))),
            "named": Skill("probe", (name: "$who")),
        },
        root: Sequence([SubTree("twice", { "k": "$n", "label": "inner" }), SubTree("named")]),
    )"#;
    let s = step_tree(text, &[], 20);
    assert_eq!(count(&s.log, "start:inner"), 2);
    assert_eq!(count(&s.log, "start:outer"), 1);
    let o = step_tree(text, &[("n", "3"), ("who", "override")], 20);
    assert_eq!(count(&o.log, "start:inner"), 3);
    assert_eq!(count(&o.log, "start:override"), 1);
}

#[test]
fn subtrees_come_from_included_files() {
    let dir = crate::support::scratch();
    crate::support::write(
        &dir,
        "lib.ron",
        r#"Tree(subtrees: { "hello": Subtree(params: { "who": "lib" }, root: Skill("probe", (name: "$who"))) })"#,
    );
    let main = crate::support::write(
        &dir,
        "main.ron",
        r#"Tree(requires: ["test"], include: ["lib.ron"], root: SubTree("hello", { "who": "main" }))"#,
    );
    let (registry, log) = crate::support::registry();
    let tree = sous_framework::load_tree(&main, &registry, &Default::default()).unwrap();
    assert_eq!(tree.leaves.len(), 1);
    let backend = sous_framework::scripted::ScriptedBackend::bimanual();
    let built = sous_framework::build::build_tree(
        &tree,
        &registry,
        sous_api::Backend::info(&backend),
        &dir,
    )
    .unwrap();
    let ex =
        sous_framework::executor::Executor::new(backend, built, vec![], crate::support::options())
            .unwrap();
    let (report, _) = ex.run();
    assert_eq!(report.status, RunStatus::Success);
    assert_eq!(*log.lock().unwrap(), ["start:main", "tick:main"]);
}

#[test]
fn a_monitor_failure_stops_motion_and_halts_the_running_skill() {
    let text = r#"Tree(
        requires: ["test"],
        monitors: [Monitor("fail_at", (at: 0.002))],
        root: Skill("probe", (name: "a", ticks: 100, moves: true)),
    )"#;
    let s = step_tree(text, &[], 50);
    assert_eq!(s.status, RunStatus::SafetyStop);
    assert_eq!(count(&s.log, "halt:a"), 1);
    let (cmd, pose) = *s.knife.last().unwrap();
    assert_eq!(
        cmd.target, pose,
        "the knife must hold still after a monitor failure"
    );
}

#[test]
fn a_huge_instant_loop_cannot_hold_up_the_control_cycle() {
    // Four billion instant attempts would stall the loop for minutes; they are spread over cycles.
    let s = step_tree(
        &tree_with_root(r#"Retry(4294967295, Skill("probe", (name: "a", succeed: false)))"#),
        &[],
        3,
    );
    assert_eq!(s.status, RunStatus::TimeLimit);
    assert_eq!(
        count(&s.log, "start:a"),
        3 * sous_framework::engine::MAX_RUNS_PER_CYCLE as usize
    );
}

#[test]
fn a_skill_that_fails_leaves_its_arm_still() {
    let s = step_tree(
        &tree_with_root(
            r#"Sequence([Skill("probe", (name: "a", ticks: 5, succeed: false, moves: true)), Wait(1.0)])"#,
        ),
        &[],
        20,
    );
    assert_eq!(s.status, RunStatus::Failure);
    let (cmd, pose) = *s.knife.last().unwrap();
    assert_eq!(
        cmd.target, pose,
        "a failed skill must not leave its arm pushing toward its last target"
    );
}

#[test]
fn halting_a_skill_keeps_the_target_a_pre_empting_sibling_just_set() {
    // The probe `b` takes over the knife in the cycle the reactive fallback halts `a`; `a`'s halt
    // must not overwrite `b`'s first target with a hold.
    let text = r#"Tree(
        requires: ["test"],
        monitors: [Monitor("post_at", (event: "go", at: 0.003))],
        root: ReactiveFallback([
            Sequence([Condition("event", (is: "go")), Skill("probe", (name: "b", ticks: 100, moves: true))]),
            Skill("probe", (name: "a", ticks: 100, moves: true)),
        ]),
    )"#;
    let s = step_tree(text, &[], 5);
    assert_eq!(count(&s.log, "halt:a"), 1);
    let (cmd, pose) = s.knife[3];
    // b pushes the knife down (slowed by the envelope's speed limit); a hold would sit at `pose`.
    assert!(
        cmd.target.translation.vector.z < pose.translation.vector.z - 1e-5,
        "b's target stands: {cmd:?} {pose:?}"
    );
}

#[test]
fn a_built_in_skill_that_panics_fails_holds_its_arm_and_the_tree_goes_on() {
    let s = step_tree(
        &tree_with_root(
            r#"Fallback([Skill("probe", (name: "a", ticks: 10, moves: true, panic_at: 3)), Skill("probe", (name: "b"))])"#,
        ),
        &[],
        20,
    );
    assert_eq!(
        s.status,
        RunStatus::Success,
        "the fallback's second child ran"
    );
    assert_eq!(count(&s.log, "tick:b"), 1);
    let (cmd, pose) = s.knife[2];
    assert_eq!(
        cmd.target, pose,
        "the panicking skill's arm holds where it is"
    );
}
