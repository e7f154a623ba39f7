//! The `.reward` files of a folder of the repository, in name order.

use std::path::PathBuf;

pub fn reward_files(dir: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{dir}: {e}"))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "reward"))
        .collect();
    files.sort();
    files
}
