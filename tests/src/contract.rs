//! The contract of every loader, for any bytes at all: a value that holds
//! together, or an error that names the file (and says where, where the
//! loader can); never a panic. The fuzz targets (`fuzz/`) call these on
//! what the fuzzer makes; the test suite replays the fuzzers' corpus and
//! the crashes they found (`fuzz/corpus/`, `fuzz/regressions/`) through
//! them on every run.

use etalon::data::{Groups, Observations, Table};
use etalon::methods::vision::{Setup, VisionData};
use etalon::urdf::{Urdf, import};
use etalon::{Model, Robot};

/// The name every loader is given for the input.
const FILE: &str = "fuzz.input";

/// The robot the data and setup loaders read for: the PUMA 560.
fn puma() -> &'static Model {
    static PUMA: std::sync::OnceLock<Model> = std::sync::OnceLock::new();
    PUMA.get_or_init(|| etalon_robots::model("puma560").expect("a shipped robot"))
}

/// The setup the vision reader reads for: a fixed camera, a 4 x 3 board.
fn board() -> &'static Setup {
    static BOARD: std::sync::OnceLock<Setup> = std::sync::OnceLock::new();
    BOARD.get_or_init(|| {
        let yaml = "image: { width: 1280, height: 1024 }\nmounting: fixed\nboard:\n  grid: { cols: 4, rows: 3, spacing: 0.03 }\n";
        Setup::from_yaml_str(yaml, "board.yaml", puma()).expect("a valid setup")
    })
}

fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

/// A robot file: a model that writes a file which loads as the same table,
/// whose kinematics evaluate; or an error naming the file.
pub fn robot_file(data: &[u8]) {
    let Some(src) = text(data) else { return };
    match Model::from_yaml_str(src, FILE) {
        Ok(m) => {
            let again = Model::from_yaml_str(&m.to_yaml(&[]), "written.yaml")
                .unwrap_or_else(|e| panic!("a loaded model writes a file that does not load: {e}"));
            assert_eq!(again.free_names(), m.free_names());
            let chain = etalon::Chain::new(m.clone());
            let prep = chain.prepare(&m.xi());
            let _ = chain.pose(&prep, &vec![0.0; m.n_readings()]);
        }
        Err(e) => {
            for one in e.all() {
                assert_eq!(one.file, FILE);
                assert!(!one.message.is_empty());
            }
        }
    }
}

/// A measurement file of each classical and grouped method (and of vision
/// with a board): values or an error naming the file.
pub fn data_file(data: &[u8]) {
    let Some(src) = text(data) else { return };
    let table = match Table::parse(src, FILE) {
        Ok(t) => t,
        Err(e) => return assert_eq!(e.file, FILE),
    };
    let model = puma();
    for orientation in [false, true] {
        if let Err(e) = Observations::from_table(&table, model, orientation) {
            assert_eq!(e.file, FILE);
        }
    }
    for column in ["ball", "plane", "pair"] {
        if let Err(e) = Groups::from_table(&table, model, column) {
            assert_eq!(e.file, FILE);
        }
    }
    if let Err(e) = VisionData::from_table(&table, model, board()) {
        assert_eq!(e.file, FILE);
    }
}

/// A camera and target setup: a setup, or an error naming the file.
pub fn setup_file(data: &[u8]) {
    let Some(src) = text(data) else { return };
    if let Err(e) = Setup::from_yaml_str(src, FILE, puma()) {
        assert_eq!(e.file, FILE);
    }
}

/// A URDF: its default chain imported to a table that loads, or an error
/// naming the file.
pub fn urdf_file(data: &[u8]) {
    let Some(src) = text(data) else { return };
    let urdf = match Urdf::parse(src, FILE) {
        Ok(u) => u,
        Err(e) => return assert!(e.to_string().starts_with(FILE), "{e}"),
    };
    match import(&urdf, None, None) {
        Ok(imp) => {
            Model::from_yaml_str(&imp.yaml, "imported.yaml")
                .unwrap_or_else(|e| panic!("an imported table does not load: {e}"));
        }
        Err(e) => assert!(e.to_string().starts_with(FILE), "{e}"),
    }
}

/// A loader's contract over any input.
pub type Contract = fn(&[u8]);

/// The contracts by fuzz target name.
pub const TARGETS: [(&str, Contract); 4] = [
    ("robot_file", robot_file),
    ("data_file", data_file),
    ("setup_file", setup_file),
    ("urdf_file", urdf_file),
];
