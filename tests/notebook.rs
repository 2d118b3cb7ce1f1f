//! `notebooks/analysis.ipynb` executed by nbclient (tests/peers/run_notebook.py, in the test
//! venv, kernel `python3` of that venv) against a `duplo-batch batch` of three fixtures, one per
//! tier: it runs without an error, its tier table shows the three tiers, and its failure-mode
//! and timeline cells draw a PNG each. The committed notebook carries no outputs.

mod common;

use common::{bin, peer_json, stdout};
use serde_json::Value;

const FIXTURES: [&str; 3] = [
    "tier1-ur5-clean",
    "tier2-panda-missed-grasp",
    "tier3-ur5-tilt-insertion",
];

fn notebook() -> String {
    format!("{}/notebooks/analysis.ipynb", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_notebook_runs_on_a_batch_of_the_fixtures() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let out = dir.path().join("batch");
    let batch = bin()
        .arg("batch")
        .args(
            FIXTURES
                .iter()
                .map(|f| format!("{}/datasets/fixtures/{f}.mcap", env!("CARGO_MANIFEST_DIR"))),
        )
        .arg("-o")
        .arg(&out)
        .arg("-q")
        .output()
        .expect("the batch runs");
    assert!(batch.status.success(), "{}", stdout(&batch));

    let ran: Value = peer_json(
        "nbclient, nbformat, polars, matplotlib, ipykernel",
        "peers/run_notebook.py",
        &[notebook(), out.display().to_string()],
    );
    assert_eq!(ran["errors"], Value::Array(vec![]), "cells raised");
    let tiers = Value::from(vec!["1", "2", "3"]);
    assert_eq!(ran["runs_tiers"], tiers, "the batch's tiers");
    assert_eq!(
        ran["tiers_shown"], tiers,
        "the tier table: {}",
        ran["tier_table"]
    );
    for cell in ["failure-modes-plot", "timeline-plot"] {
        let types = ran["figures"][cell].as_array().expect("output types");
        assert!(
            types.iter().any(|t| t == "image/png"),
            "{cell} drew no PNG: {types:?}"
        );
    }
}

#[test]
fn the_committed_notebook_has_no_outputs() {
    let text = std::fs::read_to_string(notebook()).expect("read the notebook");
    let nb: Value = serde_json::from_str(&text).expect("the notebook is JSON");
    let cells = nb["cells"].as_array().expect("cells");
    assert!(cells.len() >= 6, "{} cells", cells.len());
    for (i, cell) in cells.iter().enumerate() {
        if cell["cell_type"] == "code" {
            assert_eq!(
                cell["outputs"],
                Value::Array(vec![]),
                "cell {i} has outputs"
            );
            assert_eq!(cell["execution_count"], Value::Null, "cell {i} was run");
        }
    }
    assert_eq!(nb["metadata"]["kernelspec"]["name"], "python3");
}
