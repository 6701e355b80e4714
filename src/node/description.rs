//! The robot from the graph (`description_source topic`): what a new URDF on
//! `robot_description` changes, in one line for the log.

use biped_model::Robot;

/// At most this many names of each kind in the line; the counts say the rest.
const SHOWN: usize = 8;

/// What changed from `old` to `new`: the robot's name, its joints and links added and
/// removed (by name), and the counts, e.g. "robot 'bolt' -> 'humanoid': 29 joints (was 6;
/// +29: ..., -6: ...), 30 links (was 9; ...)".
pub fn changes(old: &Robot, new: &Robot) -> String {
    let name = if old.name == new.name { format!("robot '{}'", new.name) } else { format!("robot '{}' -> '{}'", old.name, new.name) };
    let joints = |r: &Robot| r.joint_names().map(str::to_string).collect::<Vec<_>>();
    let links = |r: &Robot| r.links.iter().map(|l| l.name.clone()).collect::<Vec<_>>();
    let fixed = |r: &Robot| r.fixed_joints.iter().map(|j| j.name.clone()).collect::<Vec<_>>();
    let mass = if old.total_mass == new.total_mass {
        format!("total mass {} kg", new.total_mass)
    } else {
        format!("total mass {} kg (was {})", new.total_mass, old.total_mass)
    };
    format!(
        "{name}: {}, {}, {}, {mass}",
        counted("joints", &joints(old), &joints(new)),
        counted("links", &links(old), &links(new)),
        counted("fixed joints", &fixed(old), &fixed(new)),
    )
}

/// "N what (was M; +added, -removed)", or "N what (same names)" when the names are the same.
fn counted(what: &str, old: &[String], new: &[String]) -> String {
    let added: Vec<&str> = new.iter().filter(|n| !old.contains(n)).map(String::as_str).collect();
    let removed: Vec<&str> = old.iter().filter(|n| !new.contains(n)).map(String::as_str).collect();
    if added.is_empty() && removed.is_empty() {
        return format!("{} {what} (same names)", new.len());
    }
    let mut parts = Vec::new();
    for (sign, names) in [("+", &added), ("-", &removed)] {
        if !names.is_empty() {
            parts.push(format!("{sign}{} [{}]", names.len(), shown(names)));
        }
    }
    format!("{} {what} (was {}; {})", new.len(), old.len(), parts.join(", "))
}

fn shown(names: &[&str]) -> String {
    let mut s = names.iter().take(SHOWN).copied().collect::<Vec<_>>().join(", ");
    if names.len() > SHOWN {
        s += ", ...";
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::settings::{topic_robot, NodeParams};

    fn gold(file: &str) -> String {
        std::fs::read_to_string(format!("{}/tests/data/gold/urdf/{file}", env!("CARGO_MANIFEST_DIR"))).unwrap()
    }

    /// Bolt to the humanoid: the counts and names as the two URDF files have them
    /// (counted here from the text, not by the model).
    #[test]
    fn the_change_names_what_was_added_and_removed() {
        let p = NodeParams { description_source: "topic".into(), ..Default::default() };
        let (bolt_text, humanoid_text) = (gold("bolt.urdf"), gold("simple_humanoid_classical.urdf"));
        let bolt = topic_robot(&p, &bolt_text, "/robot_description").unwrap();
        let humanoid = topic_robot(&p, &humanoid_text, "/robot_description").unwrap();
        assert_eq!(bolt.source, "topic /robot_description (URDF)");
        let count = |text: &str, tag: &str| text.matches(tag).count();
        let movable = |text: &str| count(text, "<joint ") - count(text, "type=\"fixed\"");
        let line = changes(&bolt.robot, &humanoid.robot);
        assert!(line.starts_with("robot 'bolt' -> 'simple_humanoid_classical': "), "{line}");
        let joints = format!("{} joints (was {}; +{} [", movable(&humanoid_text), movable(&bolt_text), movable(&humanoid_text));
        assert!(line.contains(&joints), "{line}");
        let links = format!("{} links (was {};", count(&humanoid_text, "<link "), count(&bolt_text, "<link "));
        assert!(line.contains(&links), "{line}");
        assert!(line.contains("FL_HFE") && line.contains(", ...]"), "{line}");
        assert!(!line.contains('\n'));
        // the same robot again: nothing added or removed
        let same = changes(&bolt.robot, &bolt.robot);
        assert!(same.starts_with("robot 'bolt': ") && same.contains("(same names)") && !same.contains("was"), "{same}");
    }

    /// An empty, an oversize and a broken URDF are refused in one line naming what is wrong.
    #[test]
    fn bad_descriptions_are_refused_by_name() {
        let p = NodeParams { description_source: "topic".into(), ..Default::default() };
        let bad = |text: &str| topic_robot(&p, text, "/robot_description").unwrap_err();
        assert_eq!(bad("  \n"), "the URDF is empty");
        let big = format!("<robot name='x'>{}</robot>", " ".repeat(biped_model::description::MAX_DESCRIPTION_BYTES as usize));
        let e = bad(&big);
        assert!(e.contains(&format!("{} bytes", big.len())) && e.contains("maximum"), "{e}");
        let e = bad("<robot name='x'><link name='a'/>");
        assert!(e.starts_with("robot from topic /robot_description: ") && !e.contains('\n'), "{e}");
        // the node's parameters apply to the received robot: feet it does not have
        let feet = NodeParams { left_foot_frame: "FL_FOOT".into(), right_foot_frame: "FR_FOOT".into(), ..p.clone() };
        let e = topic_robot(&feet, &gold("simple_humanoid_classical.urdf"), "/robot_description").unwrap_err();
        assert!(e.contains("left_foot_frame") && e.contains("FL_FOOT"), "{e}");
        assert!(topic_robot(&feet, &gold("bolt.urdf"), "/robot_description").is_ok());
    }
}
