//! The simulated execution (no rendering): plan, motion, state machine and the visible
//! consequence of every fault mode, on the reference 7-brick structure. Executed plan:
//! 0 4x2_brick_3, 1 2x2_brick_2, 2-3 the unit's bricks built on the staging area
//! (2x2_brick_1, 2x2_brick_9), 4 the unit, 5 2x2_brick_4, 6 2x2_brick_7, 7 2x2_brick_5.

use duplo_batch::model::{Catalog, TargetSpec};
use duplo_batch::msg::ExecutionEvent;
use duplo_batch::robot::{GripperModel, RobotModel, gripper::DEFAULT_GRASP_COMPLIANCE_M};
use duplo_batch::synth::SynthError;
use duplo_batch::synth::execute::{
    Attached, BrickInfo, ExecSettings, ROBOTIQ_TCP_OFFSET_M, RunStatus, Timeline, execute,
};
use duplo_batch::synth::fault::{Fault, FaultMode};
use duplo_batch::synth::run::{RunConfig, Simulation, simulate, target_poses};
use nalgebra::{Isometry3, Vector3};

/// One cycle: the definition's states without PLAN, DONE and FAILED.
fn cycle() -> &'static [&'static str] {
    &ExecutionEvent::STATES[1..10]
}

fn reference_config() -> RunConfig {
    let text = duplo_batch::REFERENCE_7_YAML.to_string();
    let spec = TargetSpec::from_yaml(&text, Catalog::embedded()).unwrap();
    RunConfig::new(spec, text, "reference-7".into())
}

fn with_faults(faults: &[&str]) -> Simulation {
    let mut c = reference_config();
    c.faults = faults.iter().map(|f| Fault::parse(f).unwrap()).collect();
    simulate(&c).unwrap()
}

fn index(name: &str) -> usize {
    reference_config()
        .spec
        .bricks
        .iter()
        .position(|b| b.name == name)
        .unwrap()
}

fn final_pose(t: &Timeline, brick: usize) -> (Isometry3<f64>, Attached) {
    let b = t.frames.last().unwrap().bricks[brick];
    (b.base_from_body, b.attached)
}

fn tilt_deg(pose: &Isometry3<f64>) -> f64 {
    (pose.rotation * Vector3::z())
        .angle(&Vector3::z())
        .to_degrees()
}

fn step_events(t: &Timeline, step: u32) -> Vec<(&str, u32, &str)> {
    t.events
        .iter()
        .filter(|e| e.step == step && !matches!(e.state.as_str(), "PLAN" | "DONE" | "FAILED"))
        .map(|e| (e.state.as_str(), e.attempt, e.result.as_str()))
        .collect()
}

#[test]
fn clean_run_builds_the_target_with_consistent_streams() {
    for robot in [RobotModel::Ur5, RobotModel::Panda] {
        let mut c = reference_config();
        c.robot = robot;
        let s = simulate(&c).unwrap();
        let t = &s.timeline;
        assert_eq!(t.status, RunStatus::Done, "{robot:?}");
        assert_eq!(s.actions.len(), 8);
        // Every brick ends seated at its target, on the assembly plate.
        let targets = target_poses(&c, &s.layout);
        for (i, want) in targets.iter().enumerate() {
            let (pose, attached) = final_pose(t, i);
            assert_eq!(attached, Attached::Assembly);
            assert!((pose.translation.vector - want.translation.vector).norm() < 1e-9);
            assert!(pose.rotation.angle_to(&want.rotation) < 1e-9);
        }
        // Events: PLAN, the nine states per step in order, DONE.
        assert_eq!(t.events.first().unwrap().state, "PLAN");
        assert_eq!(t.events.last().unwrap().state, "DONE");
        for step in 0..8 {
            let ev: Vec<_> = step_events(t, step).into_iter().map(|e| e.0).collect();
            assert_eq!(ev, cycle(), "{robot:?} step {step}");
        }
        assert!(
            t.events
                .windows(2)
                .all(|w| w[0].stamp_nanos <= w[1].stamp_nanos)
        );
        // Joint states at the arm's rate; FK of the arm joints is the recorded TCP.
        let arm = robot.robot();
        let dt = (1e9 / arm.joint_state_rate_hz()).round() as i64;
        assert!(t.joints.windows(2).all(|w| w[1].t_ns - w[0].t_ns == dt));
        let gripper = robot.gripper();
        let tool0_from_tcp = duplo_batch::synth::execute::tool0_from_tcp(robot);
        for row in t.joints.iter().step_by(97) {
            let dof = arm.dof();
            let base_from_tool0 = arm.fk(&row.position[..dof]).unwrap();
            let base_from_tool0 = match robot {
                RobotModel::Ur5 => base_from_tool0,
                RobotModel::Panda => base_from_tool0 * tool0_from_tcp.inverse(),
            };
            assert!(
                (base_from_tool0.translation.vector - row.base_from_tool0.translation.vector)
                    .norm()
                    < 1e-6
            );
            assert!(
                ((base_from_tool0 * tool0_from_tcp).translation.vector
                    - row.base_from_tcp.translation.vector)
                    .norm()
                    < 1e-6
            );
            let opening = gripper
                .opening_from_joint_positions(&row.position[dof..])
                .unwrap();
            assert!((opening - row.opening_m).abs() < 1e-9);
        }
        // Camera frames at 15 Hz from the first sample on.
        let period = 1e9 / 15.0;
        for (k, f) in t.frames.iter().enumerate() {
            assert_eq!(f.t_ns, t.start_ns + (k as f64 * period).round() as i64);
        }
        // A held brick is squeezed to its width minus the compliance.
        let held: Vec<_> = t
            .frames
            .iter()
            .filter(|f| f.bricks[index("4x2_brick_3")].attached == Attached::Gripper)
            .collect();
        assert!(held.len() > 5);
        let width = 2.0 * 0.016;
        for f in &held {
            assert!(
                (f.opening_m - (width - DEFAULT_GRASP_COMPLIANCE_M)).abs() < 1e-9,
                "{}",
                f.opening_m
            );
        }
        if robot == RobotModel::Ur5 {
            assert_eq!(gripper, GripperModel::Robotiq2F85);
            assert_eq!(tool0_from_tcp.translation.z, ROBOTIQ_TCP_OFFSET_M);
        }
    }
}

#[test]
fn same_inputs_give_the_same_timeline() {
    let a = with_faults(&["missed_grasp@1", "press_topple@6"]);
    let b = with_faults(&["missed_grasp@1", "press_topple@6"]);
    assert_eq!(a.timeline, b.timeline);
    let mut c = reference_config();
    c.seed = 1;
    let other = simulate(&c).unwrap();
    assert_ne!(other.layout.initial, a.layout.initial);
}

#[test]
fn missed_grasp_closes_on_nothing_and_retries() {
    let s = with_faults(&["missed_grasp@1:2"]);
    let t = &s.timeline;
    assert_eq!(t.status, RunStatus::Done);
    let ev = step_events(t, 1);
    let retries: Vec<_> = ev
        .iter()
        .filter(|e| e.0 == "GRASP" && e.2 == "retry")
        .collect();
    assert_eq!(retries.len(), 2);
    assert_eq!(ev.last().unwrap(), &("RETREAT", 3, "ok"));
    let detail = &t
        .events
        .iter()
        .find(|e| e.result == "retry")
        .unwrap()
        .detail;
    assert!(
        detail.contains("closed on nothing: width 0.0 mm"),
        "{detail}"
    );
    assert_eq!(t.faults.len(), 1);
    assert_eq!(
        (t.faults[0].step, t.faults[0].mode.as_str()),
        (1, FaultMode::MissedGrasp.name())
    );
    // More misses than the profile's retries fail the step and the run.
    let s = with_faults(&["missed_grasp@1:5"]);
    assert!(matches!(&s.timeline.status, RunStatus::Failed(d) if d.contains("closed on nothing")));
    assert_eq!(s.timeline.events.last().unwrap().state, "FAILED");
}

#[test]
fn a_run_that_fails_early_injects_only_the_faults_before_the_failure() {
    let s = with_faults(&["missed_grasp@1:5", "press_topple@6", "timeout@7"]);
    assert!(matches!(&s.timeline.status, RunStatus::Failed(d) if d.starts_with("step 1: ")));
    assert_eq!(s.faults, [Fault::parse("missed_grasp@1:5").unwrap()]);
    assert_eq!(s.timeline.faults.len(), 1);
    // All of them when the run gets there.
    let s = with_faults(&["missed_grasp@1:1", "press_topple@6"]);
    assert_eq!(s.timeline.status, RunStatus::Done);
    let names: Vec<String> = s.faults.iter().map(Fault::to_string).collect();
    assert_eq!(names, ["missed_grasp@1:1", "press_topple@6:1"]);
}

#[test]
fn incomplete_insertion_leaves_the_brick_above_seated() {
    let clean = with_faults(&[]);
    let s = with_faults(&["incomplete_insertion@5:0.005"]);
    let b = index("2x2_brick_4");
    let dz =
        final_pose(&s.timeline, b).0.translation.z - final_pose(&clean.timeline, b).0.translation.z;
    assert!((dz - 0.005).abs() < 1e-9, "{dz}");
    assert_eq!(s.timeline.faults[0].brick, "2x2_brick_4");
}

#[test]
fn off_center_closure_and_high_grasp_leave_the_brick_tilted() {
    for (fault, min_deg) in [
        ("off_center_closure@1:0.006", 4.0),
        ("high_grasp_point@1:0.007", 7.0),
        ("small_part_tilt@1:8", 7.9),
    ] {
        let s = with_faults(&[fault]);
        let b = index("2x2_brick_2");
        let (pose, attached) = final_pose(&s.timeline, b);
        assert_eq!(attached, Attached::Assembly);
        let tilt = tilt_deg(&pose);
        assert!(tilt > min_deg && tilt < 20.0, "{fault}: {tilt}");
        // Carried tilted: the in-hand pose already shows it.
        let carried = s
            .timeline
            .frames
            .iter()
            .filter(|f| f.bricks[b].attached == Attached::Gripper)
            .map(|f| tilt_deg(&f.bricks[b].base_from_body))
            .fold(0.0, f64::max);
        assert!(carried > min_deg * 0.9, "{fault}: {carried}");
    }
}

#[test]
fn grasp_slip_narrows_the_grasp_or_drops_the_brick() {
    let s = with_faults(&["grasp_slip@0:0.005"]);
    assert_eq!(s.timeline.status, RunStatus::Done);
    let b = index("4x2_brick_3");
    let widths: Vec<f64> = s
        .timeline
        .frames
        .iter()
        .filter(|f| f.bricks[b].attached == Attached::Gripper)
        .map(|f| f.opening_m)
        .collect();
    let (lo, hi) = widths
        .iter()
        .fold((f64::MAX, 0.0f64), |(l, h), &w| (l.min(w), h.max(w)));
    assert!(hi - lo > 0.0005, "{lo} {hi}");
    let s = with_faults(&["grasp_slip@0:0.03"]);
    assert!(matches!(&s.timeline.status, RunStatus::Failed(d) if d.contains("object lost")));
    let (pose, attached) = final_pose(&s.timeline, b);
    assert_eq!(attached, Attached::Loose);
    assert!(tilt_deg(&pose) < 1e-6);
}

#[test]
fn press_topple_knocks_bricks_off_the_structure() {
    let s = with_faults(&["press_topple@6:1"]);
    let loose: Vec<_> = s
        .timeline
        .frames
        .last()
        .unwrap()
        .bricks
        .iter()
        .filter(|b| b.attached == Attached::Loose)
        .collect();
    assert_eq!(loose.len(), 1);
}

#[test]
fn a_press_never_knocks_away_what_it_presses_onto() {
    // Two bricks on the plate, a third pressed onto the second: a press that may knock two
    // bricks knocks the first, never the one under the press (it would leave the pressed
    // brick on nothing).
    let text = "blocks:\n\
        - {name: a, type: brick_2x2, color: green, pos: [-0.032, 0.18, 0], rotation: [0, 0, 90]}\n\
        - {name: b, type: brick_2x2, color: yellow, pos: [0.032, 0.18, 0]}\n\
        - {name: c, type: brick_2x2, color: yellow, pos: [0.032, 0.18, 0.0192], rotation: [0, 0, 90]}\n";
    let spec = TargetSpec::from_yaml(text, Catalog::embedded()).unwrap();
    let mut c = RunConfig::new(spec, text.into(), "press".into());
    c.faults = vec![Fault::parse("press_topple@2:2").unwrap()];
    let s = simulate(&c).unwrap();
    let last = s.timeline.frames.last().unwrap();
    let attached: Vec<Attached> = last.bricks.iter().map(|b| b.attached).collect();
    assert_eq!(
        attached,
        [Attached::Loose, Attached::Assembly, Attached::Assembly]
    );
}

#[test]
fn accumulated_offset_grows_step_by_step() {
    let clean = with_faults(&[]);
    let s = with_faults(&["accumulated_offset@5:0.002"]);
    let off = |name: &str| {
        (final_pose(&s.timeline, index(name)).0.translation.vector
            - final_pose(&clean.timeline, index(name))
                .0
                .translation
                .vector)
            .norm()
    };
    assert!(off("4x2_brick_3") < 1e-12);
    assert!((off("2x2_brick_4") - 0.002).abs() < 1e-9);
    assert!((off("2x2_brick_7") - 0.004).abs() < 1e-9);
    assert!((off("2x2_brick_5") - 0.006).abs() < 1e-9);
}

#[test]
fn phantom_detection_shows_a_glare_the_robot_reaches_for() {
    let s = with_faults(&["phantom_detection@0"]);
    let t = &s.timeline;
    assert_eq!(t.status, RunStatus::Done);
    assert!(t.frames.iter().any(|f| !f.glare.is_empty()));
    assert!(t.frames.last().unwrap().glare.is_empty());
    assert_eq!(
        step_events(t, 0).iter().filter(|e| e.2 == "retry").count(),
        1
    );
}

#[test]
fn timeout_stops_the_run_at_its_time_limit() {
    let s = with_faults(&["timeout@2"]);
    let t = &s.timeline;
    assert!(matches!(&t.status, RunStatus::Failed(d) if d.contains("timeout")));
    let failed = t.events.last().unwrap();
    assert_eq!(failed.state, "FAILED");
    assert!(((failed.stamp_nanos - t.start_ns) as f64 / 1e9 - 200.0).abs() < 0.01);
}

#[test]
fn a_fault_beyond_the_executed_plan_is_an_error() {
    let mut c = reference_config();
    c.faults = vec![Fault::parse("missed_grasp@8").unwrap()];
    let err = simulate(&c).unwrap_err();
    assert!(matches!(err, SynthError::Fault { .. }));
    assert!(
        err.to_string()
            .contains("beyond the executed plan's 8 steps"),
        "{err}"
    );
}

#[test]
fn every_tier_structure_is_built_by_both_robots() {
    let mut runs = 0;
    for tier in 1..=4 {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("datasets/structures/tier{tier}"));
        let mut files: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        for file in files {
            let text = std::fs::read_to_string(&file).unwrap();
            let spec = TargetSpec::from_yaml(&text, Catalog::embedded()).unwrap();
            for robot in [RobotModel::Ur5, RobotModel::Panda] {
                let mut c = RunConfig::new(spec.clone(), text.clone(), "t".into());
                c.robot = robot;
                let s =
                    simulate(&c).unwrap_or_else(|e| panic!("{} {robot:?}: {e}", file.display()));
                assert_eq!(
                    s.timeline.status,
                    RunStatus::Done,
                    "{} {robot:?}",
                    file.display()
                );
                let targets = target_poses(&c, &s.layout);
                for (i, want) in targets.iter().enumerate() {
                    let (pose, attached) = final_pose(&s.timeline, i);
                    assert_eq!(attached, Attached::Assembly);
                    assert!((pose.translation.vector - want.translation.vector).norm() < 1e-9);
                }
                runs += 1;
            }
        }
    }
    assert_eq!(runs, 240);
}

#[test]
fn a_goal_out_of_reach_names_the_pose_its_distance_and_the_reach_once() {
    let c = reference_config();
    let s = simulate(&c).unwrap();
    let mut actions = s.actions.clone();
    // The first brick's target moved 1.2 m out along the base's x axis, level and turned as the
    // plan turns it.
    let target = &mut actions[0].targets[0];
    target.translation.x = 1.2;
    target.translation.y = 0.0;
    let bricks: Vec<BrickInfo> = c
        .spec
        .bricks
        .iter()
        .map(|b| BrickInfo {
            name: b.name.clone(),
            studs: b.studs,
            height_m: b.height_m,
        })
        .collect();
    let settings = |robot| ExecSettings {
        robot,
        profile: &c.profile,
        camera_rate_hz: c.camera.rate_hz,
        time_limit_s: c.time_limit_s,
        start_ns: c.start_ns,
        faults: &[],
        seed: c.seed,
        base_from_assembly_plate: s.layout.base_from_assembly_plate,
        pitch_m: c.spec.stud_pitch_m,
    };
    let err = execute(
        &actions,
        &s.layout.initial,
        &bricks,
        &settings(RobotModel::Ur5),
    )
    .unwrap_err();
    assert!(matches!(err, SynthError::Motion { step: 0, .. }), "{err:?}");
    assert_eq!(
        err.to_string(),
        "step 0 (brick \"4x2_brick_3\"), PREPLACE, TCP goal (1.200, 0.000, 0.079) m in base: \
         ur5: no inverse-kinematics solution 1.200 m from the base axis (reach 0.850 m)"
    );
    // Said once: no wrapped source repeats it in a printed chain.
    assert!(std::error::Error::source(&err).is_none());
    // The Panda's numeric solver says how far it got, then the same facts.
    let err = execute(
        &actions,
        &s.layout.initial,
        &bricks,
        &settings(RobotModel::Panda),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.starts_with(
            "step 0 (brick \"4x2_brick_3\"), PREPLACE, TCP goal (1.200, 0.000, 0.079) m in \
             base: panda: inverse kinematics did not converge in "
        ),
        "{err}"
    );
    assert!(
        err.ends_with(" 1.200 m from the base axis (reach 0.855 m)"),
        "{err}"
    );
}
