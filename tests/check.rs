//! `duplo-batch check` on a batch of the fixture recordings: the shipped expectations
//! (`datasets/fixtures/expected.yaml`) hold (exit 0); expectations the runs do not meet are each
//! listed with what was expected and what was measured (exit 1); a bad expectations file is a
//! one-line error naming the file and the place.

mod common;

use common::{run, stderr, stdout, write_file};

fn fixtures_dir() -> String {
    format!("{}/datasets/fixtures", env!("CARGO_MANIFEST_DIR"))
}

fn expected_yaml() -> String {
    format!("{}/expected.yaml", fixtures_dir())
}

#[test]
fn the_fixture_batch_meets_its_expectations_and_each_difference_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let b = run(&["batch", "-q", &fixtures_dir(), "-o", o]);
    assert!(b.status.success(), "{}", stderr(&b));

    let expect = expected_yaml();
    let c = run(&["check", o, "--expect", &expect]);
    assert_eq!(c.status.code(), Some(0), "{}{}", stdout(&c), stderr(&c));
    assert_eq!(
        stdout(&c),
        format!("check: 4 recordings expected ({expect}), 4 as expected, 0 differ\n")
    );

    let wrong = write_file(
        tmp.path(),
        "wrong.yaml",
        "runs:\n  tier1-ur5-clean.mcap:\n    success: false\n    labels: [timeout]\n    metrics:\n      planning_time_s: {max: 0.5}\n      steps: {min: 2, max: 2}\n  tier3-ur5-tilt-insertion.mcap:\n    labels: [incomplete_insertion, small_part_tilt]\n  nowhere.mcap:\n    success: true\n",
    );
    let c = run(&["check", o, "--expect", &wrong]);
    assert_eq!(c.status.code(), Some(1), "{}", stderr(&c));
    let text = stdout(&c);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        format!("check: 3 recordings expected ({wrong}), 0 as expected, 3 differ")
    );
    assert_eq!(lines[1], "differs: nowhere.mcap: not in the batch");
    assert!(
        lines[2].starts_with("differs: tier1-ur5-clean.mcap (run 7fa9c1caf3ea): success: expected false, measured true; labels: expected timeout, measured none (missing timeout); planning_time_s: expected at most 0.5, measured "),
        "{}",
        lines[2]
    );
    assert_eq!(
        lines[3],
        "differs: tier3-ur5-tilt-insertion.mcap (run 97705849f8be): labels: expected incomplete_insertion, small_part_tilt, measured incomplete_insertion (missing small_part_tilt)"
    );
    assert!(
        lines[4].starts_with("unchecked (no expectations): "),
        "{text}"
    );
    assert_eq!(lines.len(), 5, "{text}");
}

#[test]
fn a_bad_expectations_file_is_one_line_naming_the_file_and_the_place() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("missing-batch");
    let o = out.to_str().unwrap();
    let cases = [
        (
            "runs:\n  a.mcap:\n    labels: [tilted]\n",
            "runs.a.mcap: unknown label \"tilted\" (known: perception_error, missed_grasp, ",
        ),
        (
            "runs:\n  a.mcap:\n    metrics:\n      speed: {max: 1}\n",
            "runs.a.mcap: unknown metric \"speed\" (known: execution_accuracy, planning_time_s, manipulation_time_s, stability_violation_rate, runtime_s, steps)",
        ),
        (
            "runs:\n  a.mcap:\n    metrics:\n      steps: {}\n",
            "runs.a.mcap: metrics.steps: give min, max or both",
        ),
        ("runs:\n  a.mcap:\n    sucess: true\n", "line 3"),
    ];
    for (i, (yaml, want)) in cases.iter().enumerate() {
        let file = write_file(tmp.path(), &format!("bad{i}.yaml"), yaml);
        let c = run(&["check", o, "--expect", &file]);
        assert_eq!(c.status.code(), Some(2), "{yaml}");
        let err = stderr(&c);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.starts_with(&format!("error: {file}: ")), "{err}");
        assert!(err.contains(want), "{yaml}: {err}");
    }
}
