//! What a batch's command line names, expanded into recordings: a file is a recording whatever
//! its name (ingest tells its format); a folder holding `metadata.yaml` is a ROS 2 bag; any
//! other folder is searched recursively for `.mcap`, `.bag` and `.db3` files and ROS 2 bag
//! folders (hidden entries skipped, symbolic links to folders not followed, entries in name
//! order); an argument with `*`, `?` or `[` is a glob (the `glob` crate, `**` included) whose
//! matches are taken as above. A name that does not exist, a glob matching nothing and a folder
//! that cannot be listed are kept as [`Input::Unusable`], so the batch's manifest names them.

use std::path::{Path, PathBuf};

/// One expanded input.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Input {
    /// A recording to replay (a file, or a ROS 2 bag folder).
    Recording(PathBuf),
    /// What an argument named that is no recording, and why.
    Unusable { input: String, reason: String },
}

impl Input {
    /// The input as the manifest names it.
    pub fn name(&self) -> String {
        match self {
            Input::Recording(p) => p.display().to_string(),
            Input::Unusable { input, .. } => input.clone(),
        }
    }
}

/// File name endings a folder search takes as recordings.
const RECORDING_EXTENSIONS: [&str; 3] = ["mcap", "bag", "db3"];

/// Every recording `args` name, in argument order then name order, each path once.
pub fn expand(args: &[String]) -> Vec<Input> {
    let mut found = Vec::new();
    for arg in args {
        if is_glob(arg) {
            expand_glob(arg, &mut found);
        } else {
            expand_path(Path::new(arg), arg, &mut found);
        }
    }
    let mut seen = std::collections::HashSet::new();
    found.retain(|i| seen.insert(i.clone()));
    found
}

fn is_glob(arg: &str) -> bool {
    arg.contains(['*', '?', '['])
}

fn expand_glob(pattern: &str, found: &mut Vec<Input>) {
    let paths = match glob::glob(pattern) {
        Ok(paths) => paths,
        Err(e) => return found.push(unusable(pattern, format!("bad glob pattern: {e}"))),
    };
    let before = found.len();
    for entry in paths {
        match entry {
            Ok(path) => {
                let name = path.display().to_string();
                expand_path(&path, &name, found);
            }
            Err(e) => found.push(unusable(&e.path().display().to_string(), e.to_string())),
        }
    }
    if found.len() == before {
        found.push(unusable(pattern, "the glob matches no recording".into()));
    }
}

fn expand_path(path: &Path, arg: &str, found: &mut Vec<Input>) {
    if path.is_file() {
        found.push(Input::Recording(path.to_path_buf()));
    } else if path.is_dir() {
        if is_ros2_bag(path) {
            found.push(Input::Recording(path.to_path_buf()));
        } else {
            let before = found.len();
            search(path, found);
            if found.len() == before {
                found.push(unusable(arg, "the folder holds no recording".into()));
            }
        }
    } else {
        found.push(unusable(arg, "no such file or folder".into()));
    }
}

fn is_ros2_bag(dir: &Path) -> bool {
    dir.join("metadata.yaml").is_file()
}

/// Recordings under `dir`, recursively, in name order.
fn search(dir: &Path, found: &mut Vec<Input>) {
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) => {
            let name = dir.display().to_string();
            return found.push(unusable(&name, format!("cannot list the folder: {e}")));
        }
    };
    let mut entries: Vec<_> = entries.filter_map(Result::ok).collect();
    entries.sort_by_key(|e| e.file_name());
    for entry in entries {
        let path = entry.path();
        if entry.file_name().to_string_lossy().starts_with('.') {
            continue;
        }
        let is_real_dir = entry.file_type().is_ok_and(|t| t.is_dir());
        if is_real_dir && is_ros2_bag(&path) {
            found.push(Input::Recording(path));
        } else if is_real_dir {
            search(&path, found);
        } else if path.is_file() && has_recording_extension(&path) {
            found.push(Input::Recording(path));
        }
    }
}

fn has_recording_extension(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| RECORDING_EXTENSIONS.contains(&e))
}

fn unusable(input: &str, reason: String) -> Input {
    Input::Unusable {
        input: input.to_string(),
        reason,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touch(p: &Path) {
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, b"x").unwrap();
    }

    #[test]
    fn folders_are_searched_in_name_order_and_bags_are_one_input() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        touch(&d.join("b/run2.mcap"));
        touch(&d.join("a/run1.bag"));
        touch(&d.join("a/notes.txt"));
        touch(&d.join("a/.hidden/run9.mcap"));
        touch(&d.join("c/bag/metadata.yaml"));
        touch(&d.join("c/bag/bag_0.db3"));
        let got = expand(&[d.display().to_string()]);
        let want: Vec<Input> = ["a/run1.bag", "b/run2.mcap", "c/bag"]
            .iter()
            .map(|p| Input::Recording(d.join(p)))
            .collect();
        assert_eq!(got, want);
    }

    #[test]
    fn globs_named_files_and_missing_inputs() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        touch(&d.join("x/one.mcap"));
        touch(&d.join("x/two.mcap"));
        touch(&d.join("x/readme.md"));
        let glob = format!("{}/x/*.mcap", d.display());
        let named = d.join("x/readme.md").display().to_string();
        let missing = d.join("nope.mcap").display().to_string();
        let nothing = format!("{}/x/*.bag", d.display());
        let got = expand(&[
            glob.clone(),
            named.clone(),
            missing.clone(),
            nothing.clone(),
            glob,
        ]);
        assert_eq!(
            got,
            vec![
                Input::Recording(d.join("x/one.mcap")),
                Input::Recording(d.join("x/two.mcap")),
                Input::Recording(d.join("x/readme.md")),
                unusable(&missing, "no such file or folder".into()),
                unusable(&nothing, "the glob matches no recording".into()),
            ]
        );
    }
}
