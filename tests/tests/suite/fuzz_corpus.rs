//! The fuzzers' corpus replayed through the loaders' contracts
//! (`etalon_tests::contract`): every input a fuzz target kept
//! (`fuzz/corpus/<target>/`, minimized) and every crash one found
//! (`fuzz/regressions/<target>/`), on every run of the suite.

use std::path::PathBuf;

use etalon_tests::contract::TARGETS;

fn inputs(kind: &str, target: &str) -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../fuzz")
        .join(kind)
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

#[test]
fn every_corpus_input_and_found_crash_keeps_the_loaders_contract() {
    for (target, contract) in TARGETS {
        let corpus = inputs("corpus", target);
        // A corpus, not an empty folder: the replay has something to replay.
        assert!(corpus.len() >= 10, "{target}: {} corpus inputs", corpus.len());
        for path in corpus.iter().chain(&inputs("regressions", target)) {
            let data = std::fs::read(path).unwrap();
            let outcome = std::panic::catch_unwind(|| contract(&data));
            assert!(outcome.is_ok(), "{target}: {} breaks the contract", path.display());
        }
    }
}
