//! The inputs every command shares: a scenario, a parameter file and `-p` overrides.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Result};
use clap::Args;
use hcas_core::params::{ParamFile, ParamValue};
use hcas_core::scenario::{Scenario, ScenarioFile};
use hcas_stack::FleetParams;

/// The repository root this binary was built from, so the defaults resolve from
/// any working directory.
const REPO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

#[derive(Args)]
pub struct Common {
    /// Scenario file [default: params/scenarios/paper.yaml].
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// ROS 2 parameter file used instead of params/paper.yaml (it must set every parameter).
    #[arg(long, value_name = "FILE")]
    params: Option<PathBuf>,
    /// Override one parameter for every node, as ROS 2's `-p name:=value`.
    #[arg(short = 'p', long = "param", value_name = "NAME:=VALUE")]
    overrides: Vec<String>,
}

pub struct Inputs {
    pub scenario: Scenario,
    pub params: FleetParams,
}

/// `given`, else `default` relative to the working directory, else to the repository.
fn resolve(given: &Option<PathBuf>, default: &str) -> PathBuf {
    match given {
        Some(p) => p.clone(),
        None if Path::new(default).exists() => PathBuf::from(default),
        None => Path::new(REPO).join(default),
    }
}

fn parse_override(text: &str) -> Result<(String, ParamValue)> {
    let (name, value) = text.split_once(":=").ok_or_else(|| {
        anyhow!("-p {text}: expected NAME:=VALUE (ROS 2 syntax, e.g. -p uav.speed_m_s:=19.0)")
    })?;
    if name.is_empty() {
        return Err(anyhow!("-p {text}: the parameter name is empty"));
    }
    let value = ParamValue::parse_cli(value).map_err(|e| anyhow!("-p {text}: {e}"))?;
    Ok((name.to_string(), value))
}

/// The files and overrides of [`Common`], unloaded (what `hcas launch` hands the nodes).
pub struct InputFiles {
    pub scenario: PathBuf,
    pub params: PathBuf,
    pub overrides: Vec<(String, ParamValue)>,
}

/// `given`, else `params/paper.yaml`, loaded.
pub fn params_file(given: &Option<PathBuf>) -> Result<ParamFile> {
    Ok(ParamFile::load(&resolve(given, "params/paper.yaml"))?)
}

impl Common {
    pub fn files(&self) -> Result<InputFiles> {
        Ok(InputFiles {
            scenario: resolve(&self.scenario, "params/scenarios/paper.yaml"),
            params: resolve(&self.params, "params/paper.yaml"),
            overrides: self
                .overrides
                .iter()
                .map(|o| parse_override(o))
                .collect::<Result<Vec<_>>>()?,
        })
    }

    pub fn load(&self) -> Result<Inputs> {
        let params_path = resolve(&self.params, "params/paper.yaml");
        let scenario_path = resolve(&self.scenario, "params/scenarios/paper.yaml");
        let files = vec![ParamFile::load(&params_path)?];
        let overrides = self
            .overrides
            .iter()
            .map(|o| parse_override(o))
            .collect::<Result<Vec<_>>>()?;
        let spec = ScenarioFile::load(&scenario_path)?;
        let params = FleetParams::resolve(&files, &overrides, &spec.uav_ids())?;
        // Paths are sampled at the simulator's V·T.
        let scenario = Scenario::build(
            spec,
            &scenario_path.display().to_string(),
            &params.sim.vehicle,
        )?;
        Ok(Inputs { scenario, params })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_use_ros_syntax() {
        assert_eq!(
            parse_override("uav.speed_m_s:=20.5").unwrap(),
            ("uav.speed_m_s".into(), ParamValue::Double(20.5))
        );
        assert!(parse_override("uav.speed_m_s=20")
            .unwrap_err()
            .to_string()
            .contains("NAME:=VALUE"));
        assert!(parse_override(":=1").is_err());
    }
}
