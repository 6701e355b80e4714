//! The ROS environment variables the node honours, as pure functions of their values.

/// ROS_DOMAIN_ID: unset or empty = 0; otherwise 0…232 (the DDS port formula's limit).
pub fn domain_id(value: Option<&str>) -> Result<u16, String> {
    match value.map(str::trim) {
        None | Some("") => Ok(0),
        Some(s) => match s.parse::<u16>() {
            Ok(d) if d <= 232 => Ok(d),
            _ => Err(format!("ROS_DOMAIN_ID='{s}' is not a domain id (an integer from 0 to 232)")),
        },
    }
}

/// Whether discovery must stay on this host: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (or
/// OFF, which RustDDS cannot do and is narrowed to LOCALHOST), or the deprecated
/// ROS_LOCALHOST_ONLY=1 with the range unset. Returns (localhost only, description,
/// warning).
pub fn discovery_range(range: Option<&str>, localhost_only: Option<&str>) -> (bool, String, Option<String>) {
    let range = range.unwrap_or_default().trim().to_ascii_uppercase();
    match range.as_str() {
        "LOCALHOST" => (true, "LOCALHOST (127.0.0.1 only)".into(), None),
        "OFF" => (
            true,
            "LOCALHOST (127.0.0.1 only)".into(),
            Some("ROS_AUTOMATIC_DISCOVERY_RANGE=OFF is not supported by RustDDS; using LOCALHOST".into()),
        ),
        "" if localhost_only.is_some_and(|v| v.trim() == "1") => {
            (true, "LOCALHOST (ROS_LOCALHOST_ONLY=1, deprecated)".into(), None)
        }
        "" => (false, "SUBNET".into(), None),
        "SUBNET" | "SYSTEM_DEFAULT" => (false, range.clone(), None),
        other => (
            false,
            "SUBNET".into(),
            Some(format!(
                "unknown ROS_AUTOMATIC_DISCOVERY_RANGE='{other}' (LOCALHOST, SUBNET, OFF, SYSTEM_DEFAULT); using SUBNET"
            )),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn domain_ids() {
        assert_eq!(domain_id(None), Ok(0));
        assert_eq!(domain_id(Some(" ")), Ok(0));
        assert_eq!(domain_id(Some("7")), Ok(7));
        assert_eq!(domain_id(Some("232")), Ok(232));
        for bad in ["233", "-1", "seven", "1.5"] {
            assert!(domain_id(Some(bad)).unwrap_err().contains("ROS_DOMAIN_ID"), "{bad}");
        }
    }

    #[test]
    fn discovery_ranges() {
        assert!(!discovery_range(None, None).0);
        assert!(discovery_range(Some("LOCALHOST"), None).0);
        assert!(discovery_range(Some("localhost"), None).0);
        let (local, _, warning) = discovery_range(Some("OFF"), None);
        assert!(local && warning.is_some());
        assert!(discovery_range(None, Some("1")).0);
        // the range, when set, wins over the deprecated variable
        assert!(!discovery_range(Some("SUBNET"), Some("1")).0);
        let (local, _, warning) = discovery_range(Some("GALAXY"), None);
        assert!(!local && warning.unwrap().contains("GALAXY"));
    }
}
