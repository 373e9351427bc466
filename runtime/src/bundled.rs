//! The robot files shipped in `robots/`, embedded so that the command-line
//! tool can name them (`--robot puma560`) without a path.

/// (name, YAML text) of every shipped robot.
pub const ROBOTS: [(&str, &str); 10] = [
    ("puma560", include_str!("../../robots/puma560.yaml")),
    ("rx90", include_str!("../../robots/rx90.yaml")),
    ("panda", include_str!("../../robots/panda.yaml")),
    ("iiwa7", include_str!("../../robots/iiwa7.yaml")),
    ("irb120", include_str!("../../robots/irb120.yaml")),
    ("meca500", include_str!("../../robots/meca500.yaml")),
    ("ur5e", include_str!("../../robots/ur5e.yaml")),
    ("scara", include_str!("../../robots/scara.yaml")),
    ("stanford", include_str!("../../robots/stanford.yaml")),
    ("positioner_2axis", include_str!("../../robots/positioner_2axis.yaml")),
];

/// The YAML of a shipped robot.
pub fn yaml(name: &str) -> Option<&'static str> {
    ROBOTS.iter().find(|(n, _)| *n == name).map(|(_, y)| *y)
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_bundled_robot_parses() {
        for (name, yaml) in super::ROBOTS {
            let m = crate::Model::from_yaml_str(yaml, name).unwrap();
            assert_eq!(m.name, name);
        }
    }
}
