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
//! | `speed_m_s`, `max_heading_rate_rad_s` | V and ω_max of the simulator's vehicle model |
//! | `oracle.hold_s`, `oracle.lookback_s`, `oracle.perception_gap_s` | the avoidability oracle's parameters |
//!
//! The last five are written together or not at all (bags written before them have
//! none); with them a report judges each failure's avoidability
//! ([`hcas_core::avoidability`]).
//!
//! Numbers are written with Rust's shortest round-trip formatting, so they read back
//! bit for bit. Other keys may be added by a writer; readers ignore keys they do not know.

use std::collections::{BTreeMap, BTreeSet};
use std::str::FromStr;

use hcas_core::avoidability::OracleParams;
use hcas_core::scenario::{MAX_STEPS, MAX_UAVS};
use hcas_core::VehicleParams;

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
    /// What the avoidability oracle needs; `None` in bags written before it.
    pub judge: Option<JudgeInfo>,
}

/// The vehicle model and oracle parameters a report judges failures with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JudgeInfo {
    /// V of the simulator's vehicle model \[m/s\].
    pub speed_m_s: f64,
    /// ω_max of the simulator's vehicle model \[rad/s\].
    pub max_heading_rate_rad_s: f64,
    /// `oracle.*` of the simulator's parameters.
    pub oracle: OracleParams,
}

/// The keys of a [`JudgeInfo`], in the order written.
const JUDGE_KEYS: [&str; 5] = [
    "speed_m_s",
    "max_heading_rate_rad_s",
    "oracle.hold_s",
    "oracle.lookback_s",
    "oracle.perception_gap_s",
];

impl RunInfo {
    /// The simulator's vehicle model, where the bag records it.
    pub fn vehicle(&self) -> Option<VehicleParams> {
        self.judge.map(|j| VehicleParams {
            speed_m_s: j.speed_m_s,
            max_heading_rate_rad_s: j.max_heading_rate_rad_s,
            period_s: self.period_s,
        })
    }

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
        .chain(self.judge.iter().flat_map(|j| {
            let values = [
                j.speed_m_s,
                j.max_heading_rate_rad_s,
                j.oracle.hold_s,
                j.oracle.lookback_s,
                j.oracle.perception_gap_s,
            ];
            JUDGE_KEYS.into_iter().zip(values.map(|v| v.to_string()))
        }))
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
        let non_negative = |key: &str| -> Result<f64, String> {
            let v: f64 = parse(map, key, "a number")?;
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                Err(format!("key {key:?} is {v}, expected a finite number ≥ 0"))
            }
        };
        let judge = match JUDGE_KEYS.iter().filter(|k| map.contains_key(**k)).count() {
            0 => None,
            _ => Some(JudgeInfo {
                speed_m_s: positive("speed_m_s")?,
                max_heading_rate_rad_s: positive("max_heading_rate_rad_s")?,
                oracle: OracleParams {
                    hold_s: non_negative("oracle.hold_s")?,
                    lookback_s: positive("oracle.lookback_s")?,
                    perception_gap_s: non_negative("oracle.perception_gap_s")?,
                },
            }),
        };
        Ok(Self {
            scenario: get(map, "scenario")?.to_string(),
            seed: parse(map, "seed", "an unsigned integer")?,
            policy: get(map, "policy")?.to_string(),
            sensing: get(map, "sensing")?.to_string(),
            radius_safe_m: positive("radius_safe_m")?,
            period_s: positive("period_s")?,
            steps,
            uav_ids,
            judge,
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
            judge: Some(JudgeInfo {
                speed_m_s: 19.0,
                max_heading_rate_rad_s: 0.6,
                oracle: OracleParams {
                    hold_s: 10.0,
                    lookback_s: 30.0,
                    perception_gap_s: 1.0,
                },
            }),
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
    fn the_judge_keys_come_all_or_none() {
        let mut m = info().to_metadata();
        for k in JUDGE_KEYS {
            m.remove(k);
        }
        assert_eq!(RunInfo::from_metadata(&m).unwrap().judge, None);
        m.insert("speed_m_s".into(), "19".into());
        let e = RunInfo::from_metadata(&m).unwrap_err();
        assert!(e.contains("\"max_heading_rate_rad_s\" is missing"), "{e}");
        let mut m = info().to_metadata();
        m.insert("oracle.lookback_s".into(), "0".into());
        assert!(RunInfo::from_metadata(&m)
            .unwrap_err()
            .contains("\"oracle.lookback_s\""));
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
