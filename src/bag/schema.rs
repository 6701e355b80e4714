//! The ros2msg schemas of the node's outputs, as rosbag2 writes them into MCAP: the
//! message's own definition, then each type it uses once, after a line of 80 `=` and
//! `MSG: package/Type`. The node's own messages come from the interface package (`msg/` at
//! the repository's root); the .msg texts in `src/bag/msg/` are ROS 2 Jazzy's (common_interfaces,
//! rcl_interfaces' builtin_interfaces, geometry2's tf2_msgs; Apache-2.0), unchanged.

/// (package/Type, definition)
const DEFINITIONS: &[(&str, &str)] = &[
    ("biped_dynamics_interfaces/BalanceMargins", include_str!("../../msg/msg/BalanceMargins.msg")),
    ("biped_dynamics_interfaces/CentroidalMomentum", include_str!("../../msg/msg/CentroidalMomentum.msg")),
    ("biped_dynamics_interfaces/Contacts", include_str!("../../msg/msg/Contacts.msg")),
    ("builtin_interfaces/Duration", include_str!("msg/builtin_interfaces/Duration.msg")),
    ("builtin_interfaces/Time", include_str!("msg/builtin_interfaces/Time.msg")),
    ("geometry_msgs/Point", include_str!("msg/geometry_msgs/Point.msg")),
    ("geometry_msgs/Point32", include_str!("msg/geometry_msgs/Point32.msg")),
    ("geometry_msgs/PointStamped", include_str!("msg/geometry_msgs/PointStamped.msg")),
    ("geometry_msgs/Polygon", include_str!("msg/geometry_msgs/Polygon.msg")),
    ("geometry_msgs/PolygonStamped", include_str!("msg/geometry_msgs/PolygonStamped.msg")),
    ("geometry_msgs/Pose", include_str!("msg/geometry_msgs/Pose.msg")),
    ("geometry_msgs/PoseArray", include_str!("msg/geometry_msgs/PoseArray.msg")),
    ("geometry_msgs/Quaternion", include_str!("msg/geometry_msgs/Quaternion.msg")),
    ("geometry_msgs/Transform", include_str!("msg/geometry_msgs/Transform.msg")),
    ("geometry_msgs/TransformStamped", include_str!("msg/geometry_msgs/TransformStamped.msg")),
    ("geometry_msgs/Vector3", include_str!("msg/geometry_msgs/Vector3.msg")),
    ("geometry_msgs/Vector3Stamped", include_str!("msg/geometry_msgs/Vector3Stamped.msg")),
    ("sensor_msgs/CompressedImage", include_str!("msg/sensor_msgs/CompressedImage.msg")),
    ("sensor_msgs/JointState", include_str!("msg/sensor_msgs/JointState.msg")),
    ("std_msgs/ColorRGBA", include_str!("msg/std_msgs/ColorRGBA.msg")),
    ("std_msgs/Header", include_str!("msg/std_msgs/Header.msg")),
    ("std_msgs/String", include_str!("msg/std_msgs/String.msg")),
    ("tf2_msgs/TFMessage", include_str!("msg/tf2_msgs/TFMessage.msg")),
    ("visualization_msgs/Marker", include_str!("msg/visualization_msgs/Marker.msg")),
    ("visualization_msgs/MarkerArray", include_str!("msg/visualization_msgs/MarkerArray.msg")),
    ("visualization_msgs/MeshFile", include_str!("msg/visualization_msgs/MeshFile.msg")),
    ("visualization_msgs/UVCoordinate", include_str!("msg/visualization_msgs/UVCoordinate.msg")),
];

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "string", "wstring",
];

fn definition(name: &str) -> Option<&'static str> {
    DEFINITIONS.iter().find(|(n, _)| *n == name).map(|(_, d)| *d)
}

/// The message types a definition's fields use, as package/Type, in field order.
fn field_types(package: &str, text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        let Some(ty) = line.split_whitespace().next() else { continue };
        if line.split_whitespace().nth(1).is_none() {
            continue;
        }
        // int32[] x, string<=10 s, float64[3] v
        let ty = ty.split(['[', '<']).next().unwrap_or(ty);
        if PRIMITIVES.contains(&ty) {
            continue;
        }
        let full = match ty.split('/').collect::<Vec<_>>().as_slice() {
            ["Header"] => "std_msgs/Header".to_string(),
            [t] => format!("{package}/{t}"),
            [p, t] | [p, "msg", t] => format!("{p}/{t}"),
            _ => ty.to_string(),
        };
        out.push(full);
    }
    out
}

/// The ros2msg schema of `type_name` (package/msg/Type), or None for a type not held here.
pub fn ros2msg(type_name: &str) -> Option<String> {
    let short = type_name.replacen("/msg/", "/", 1);
    let mut text = definition(&short)?.to_string();
    // every type used, directly or not, once, in the order first met (as rosbag2)
    let mut seen = vec![short.clone()];
    let mut queue = vec![short];
    while let Some(name) = queue.first().cloned() {
        queue.remove(0);
        let package = name.split('/').next().unwrap_or("");
        for dep in field_types(package, definition(&name)?) {
            if seen.contains(&dep) {
                continue;
            }
            let body = definition(&dep)?;
            if !text.ends_with('\n') {
                text.push('\n');
            }
            text.push_str(&"=".repeat(80));
            text.push_str(&format!("\nMSG: {dep}\n{body}"));
            seen.push(dep.clone());
            queue.push(dep);
        }
    }
    Some(text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::offline::Topic;

    #[test]
    fn every_output_has_a_complete_schema() {
        for t in Topic::ALL {
            let s = ros2msg(t.type_name()).unwrap_or_else(|| panic!("no schema for {}", t.type_name()));
            let sections: Vec<&str> = s.lines().filter(|l| l.starts_with("MSG: ")).collect();
            // each used type once
            let mut unique = sections.clone();
            unique.sort();
            unique.dedup();
            assert_eq!(unique.len(), sections.len(), "{s}");
        }
        let marker = ros2msg("visualization_msgs/msg/MarkerArray").unwrap();
        for dep in [
            "MSG: visualization_msgs/Marker",
            "MSG: std_msgs/Header",
            "MSG: builtin_interfaces/Time",
            "MSG: builtin_interfaces/Duration",
            "MSG: geometry_msgs/Pose",
            "MSG: std_msgs/ColorRGBA",
            "MSG: sensor_msgs/CompressedImage",
            "MSG: visualization_msgs/UVCoordinate",
            "MSG: visualization_msgs/MeshFile",
        ] {
            assert!(marker.lines().any(|l| l == dep), "{dep} missing");
        }
        let sections = |t: &str| -> Vec<String> {
            ros2msg(t).unwrap().lines().filter_map(|l| l.strip_prefix("MSG: ")).map(str::to_string).collect()
        };
        // rosbag2's order: breadth first, each once
        assert_eq!(sections("geometry_msgs/msg/PolygonStamped"), ["std_msgs/Header", "geometry_msgs/Polygon", "builtin_interfaces/Time", "geometry_msgs/Point32"]);
        assert_eq!(sections("biped_dynamics_interfaces/msg/Contacts"), ["std_msgs/Header", "builtin_interfaces/Time"]);
        assert_eq!(sections("sensor_msgs/msg/JointState"), ["std_msgs/Header", "builtin_interfaces/Time"]);
        assert!(ros2msg("biped_dynamics_interfaces/msg/BalanceMargins").unwrap().contains("float64 zmp_margin"));
        assert!(ros2msg("std_msgs/msg/String").unwrap().starts_with("# This was originally provided"));
        assert_eq!(ros2msg("sensor_msgs/msg/Imu"), None);
    }
}
