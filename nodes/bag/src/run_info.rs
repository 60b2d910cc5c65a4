//! The run parameters stored in a bag, so that a report needs nothing but the bag.
//!
//! They are one MCAP metadata record named [`RUN_METADATA`] (`hcas_run`), written by
//! [`crate::BagWriter::write_run_info`] right after the bag is created (so that a bag
//! whose recorder was killed still has it), with these string keys:
//!
//! | key | value |
//! |---|---|
//! | `scenario` | scenario name (e.g. `paper`) |
//! | `seed` | the run's seed, decimal `u64` |
//! | `policy` | arbiter policy (`hierarchical`, `dmpc_only`, `track_only`) |
//! | `sensing` | sensing mode (`deterministic`, `probabilistic`) |
//! | `radius_safe_m` | R_s (m), the collision radius of the metrics |
//! | `period_s` | T (s), the step period |
//! | `steps` | steps the run was asked to fly (frames 0..=steps) |
//! | `uav_ids` | the fleet's ids in scenario order, comma-separated (`1,2,3`) |
//!
//! Numbers are written with Rust's shortest round-trip formatting, so they read back
//! bit for bit. Other keys may be added by a writer; readers ignore keys they do not know.

use std::collections::{BTreeMap, BTreeSet};
use std::str::FromStr;

use hcas_core::scenario::{MAX_STEPS, MAX_UAVS};

/// Name of the metadata record holding the run parameters.
pub const RUN_METADATA: &str = "hcas_run";

/// The run parameters of a recorded run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunInfo {
    /// Scenario name.
    pub scenario: String,
    /// Seed of the run.
    pub seed: u64,
    /// Arbiter policy name.
    pub policy: String,
    /// Sensing mode name.
    pub sensing: String,
    /// R_s (m).
    pub radius_safe_m: f64,
    /// T (s).
    pub period_s: f64,
    /// Steps asked for (frames 0..=steps).
    pub steps: u64,
    /// Fleet ids in scenario order (the order of the metrics' frames).
    pub uav_ids: Vec<u32>,
}

impl RunInfo {
    /// The metadata record's key/value map.
    pub fn to_metadata(&self) -> BTreeMap<String, String> {
        let ids = self
            .uav_ids
            .iter()
            .map(u32::to_string)
            .collect::<Vec<_>>()
            .join(",");
        [
            ("scenario", self.scenario.clone()),
            ("seed", self.seed.to_string()),
            ("policy", self.policy.clone()),
            ("sensing", self.sensing.clone()),
            ("radius_safe_m", self.radius_safe_m.to_string()),
            ("period_s", self.period_s.to_string()),
            ("steps", self.steps.to_string()),
            ("uav_ids", ids),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
    }

    /// Reads the record's map back. The error names the key and what was expected.
    pub fn from_metadata(map: &BTreeMap<String, String>) -> Result<Self, String> {
        fn get<'a>(map: &'a BTreeMap<String, String>, key: &str) -> Result<&'a str, String> {
            map.get(key)
                .map(String::as_str)
                .ok_or_else(|| format!("key {key:?} is missing"))
        }
        fn parse<T: FromStr>(
            map: &BTreeMap<String, String>,
            key: &str,
            what: &str,
        ) -> Result<T, String> {
            let v = get(map, key)?;
            v.trim()
                .parse()
                .map_err(|_| format!("key {key:?} is {v:?}, expected {what}"))
        }
        let positive = |key: &str| -> Result<f64, String> {
            let v: f64 = parse(map, key, "a number")?;
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(format!("key {key:?} is {v}, expected a finite number > 0"))
            }
        };
        let ids_text = get(map, "uav_ids")?;
        let uav_ids = if ids_text.trim().is_empty() {
            Vec::new()
        } else {
            ids_text
                .split(',')
                .map(|s| s.trim().parse::<u32>())
                .collect::<Result<Vec<_>, _>>()
                .map_err(|_| {
                    format!(
                        "key \"uav_ids\" is {ids_text:?}, expected comma-separated UAV ids (u32)"
                    )
                })?
        };
        // The bounds of a scenario (hcas_core::scenario): what no run records.
        if uav_ids.len() > MAX_UAVS || uav_ids.iter().collect::<BTreeSet<_>>().len() < uav_ids.len()
        {
            return Err(format!(
                "key \"uav_ids\" is {ids_text:?}, expected at most {MAX_UAVS} distinct UAV ids"
            ));
        }
        let steps: u64 = parse(map, "steps", "an unsigned integer")?;
        if steps > MAX_STEPS {
            return Err(format!(
                "key \"steps\" is {steps}, expected at most {MAX_STEPS} (a scenario's bound)"
            ));
        }
        Ok(Self {
            scenario: get(map, "scenario")?.to_string(),
            seed: parse(map, "seed", "an unsigned integer")?,
            policy: get(map, "policy")?.to_string(),
            sensing: get(map, "sensing")?.to_string(),
            radius_safe_m: positive("radius_safe_m")?,
            period_s: positive("period_s")?,
            steps,
            uav_ids,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info() -> RunInfo {
        RunInfo {
            scenario: "paper".into(),
            seed: 18_446_744_073_709_551_615,
            policy: "hierarchical".into(),
            sensing: "probabilistic".into(),
            radius_safe_m: 30.0,
            period_s: 0.1,
            steps: 5000,
            uav_ids: vec![3, 1, 2],
        }
    }

    #[test]
    fn round_trips_bit_for_bit() {
        let i = RunInfo {
            period_s: 0.1 + 0.2,
            ..info()
        };
        assert_eq!(RunInfo::from_metadata(&i.to_metadata()).unwrap(), i);
    }

    #[test]
    fn errors_name_the_key() {
        let mut m = info().to_metadata();
        m.insert("period_s".into(), "fast".into());
        let e = RunInfo::from_metadata(&m).unwrap_err();
        assert!(
            e.contains("\"period_s\"") && e.contains("expected a number"),
            "{e}"
        );
        m.insert("period_s".into(), "-1".into());
        assert!(RunInfo::from_metadata(&m).unwrap_err().contains("> 0"));
        m.insert("period_s".into(), "0.1".into());
        m.insert("steps".into(), "18446744073709551615".into());
        assert!(RunInfo::from_metadata(&m)
            .unwrap_err()
            .contains("expected at most 1000000"));
        m.insert("steps".into(), "50".into());
        m.insert("uav_ids".into(), "1,2,1".into());
        assert!(RunInfo::from_metadata(&m)
            .unwrap_err()
            .contains("distinct UAV ids"));
        m.insert("uav_ids".into(), "3,1,2".into());
        m.remove("seed");
        assert!(RunInfo::from_metadata(&m)
            .unwrap_err()
            .contains("\"seed\" is missing"));
    }
}
