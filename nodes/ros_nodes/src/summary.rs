//! The run summary `sensing_sim` writes at the end of a run (parameter
//! `summary_file`), which `hcas launch` reads to print the metrics table: the
//! metrics computed by the same [`hcas_core::metrics`] code as in-process runs,
//! from the simulator's ground truth and the layer of each applied command, and
//! the ground-truth frames of every step; the launcher adds the nodes lost in a
//! realtime run.

use std::path::Path;

use anyhow::{Context, Result};
use hcas_core::metrics::{RunMetrics, TruthFrame};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    pub scenario: String,
    pub seed: u64,
    pub steps: u64,
    pub sensing: String,
    /// `lockstep` or `realtime`.
    pub stepping: String,
    /// Wall time from step 0 to the last step \[s\].
    pub wall_s: f64,
    pub metrics: RunMetrics,
    /// Frames k = 0..=steps.
    pub frames: Vec<TruthFrame>,
    /// Nodes that exited before the run ended (realtime; set by the launcher).
    #[serde(default)]
    pub lost_nodes: Vec<crate::launch::LostNode>,
}

impl RunSummary {
    pub fn write(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string(self).context("encode the run summary")?;
        // Written whole then renamed, so a reader never sees half a file.
        let tmp = path.with_extension("json.partial");
        std::fs::write(&tmp, text).with_context(|| format!("write {}", tmp.display()))?;
        std::fs::rename(&tmp, path)
            .with_context(|| format!("rename {} to {}", tmp.display(), path.display()))
    }

    pub fn read(path: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("read {}", path.display()))?;
        serde_json::from_str(&text)
            .with_context(|| format!("{}: not an hcas run summary", path.display()))
    }
}
