//! Plots of a scenario and of a run, drawn with plotters as SVG or PNG (chosen by the
//! file's extension). A layout (one frame) is the map alone; a run adds, beside the
//! map, each UAV's distance to its nearest object, the layer in command and the
//! heading rate over time ([`series`]).
//!
//! Text is drawn with the DejaVu Sans subset compiled into the binary
//! (`nodes/hcas/assets/`), so a plot looks the same on every machine.

mod series;
mod tracks;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::{anyhow, Result};
use hcas_core::avoidability::Avoidability;
use hcas_core::metrics::{RunMetrics, TruthFrame};
use hcas_core::path::ClosedPath;
use hcas_core::scenario::{Arena, Scenario};
use hcas_core::UavState;
use hcas_stack::FleetParams;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The font of every plot's text (see `nodes/hcas/assets/README.md`).
const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans-subset.ttf");

/// Pixels of the map (square) and of the time panels' column beside it.
const MAP_PX: u32 = 900;
const SERIES_PX: u32 = 760;

/// What a plot draws.
pub struct RunPlot<'a> {
    /// The scenario's name, in the title.
    pub name: &'a str,
    /// The area drawn: the scenario's arena, or when `None` the area the paths and
    /// frames cover (a run known only from its bag).
    pub arena: Option<Arena>,
    /// Each UAV's reference path, (UAV id, path), in frame order.
    pub paths: Vec<(u32, &'a ClosedPath)>,
    /// Frames 0..=k; just the initial frame for a layout.
    pub frames: &'a [TruthFrame],
    pub metrics: &'a RunMetrics,
    /// T \[s\]: frame k is at k·T.
    pub period_s: f64,
    /// R_s \[m\], drawn on the distance panel.
    pub radius_safe_m: f64,
    /// ω_max \[rad/s\], drawn on the heading-rate panel where known.
    pub max_heading_rate_rad_s: Option<f64>,
    /// The escape the avoidability oracle found for each avoidable failure, as the
    /// states it flies (empty where the run was not judged).
    pub escapes: Vec<Vec<UavState>>,
}

impl<'a> RunPlot<'a> {
    /// A run (or layout) of `scenario` flown in-process with `params`.
    pub fn of_scenario(
        scenario: &'a Scenario,
        params: &FleetParams,
        frames: &'a [TruthFrame],
        metrics: &'a RunMetrics,
    ) -> Self {
        Self {
            name: &scenario.spec.name,
            arena: Some(scenario.spec.arena_m),
            paths: scenario
                .spec
                .uavs
                .iter()
                .map(|u| u.id)
                .zip(&scenario.paths)
                .collect(),
            frames,
            metrics,
            period_s: params.sim.vehicle.period_s,
            radius_safe_m: params.sim.regions.radius_safe_m,
            max_heading_rate_rad_s: Some(params.sim.vehicle.max_heading_rate_rad_s),
            escapes: escapes(params, metrics),
        }
    }
}

/// The states of each escape of `metrics`' avoidable failures, flown with the
/// simulator's model.
fn escapes(params: &FleetParams, metrics: &RunMetrics) -> Vec<Vec<UavState>> {
    metrics
        .avoidability
        .iter()
        .filter_map(|v| match v {
            Avoidability::Avoidable(escape) => Some(escape.states(&params.sim.vehicle)),
            _ => None,
        })
        .collect()
}

/// The image formats a plot is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Svg,
    Png,
}

impl Format {
    /// The format a file name asks for: `.svg` or `.png`, in any case.
    fn of(path: &Path) -> Result<Self, String> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("svg") => Ok(Self::Svg),
            Some("png") => Ok(Self::Png),
            _ => Err(format!(
                "plot file {}: expected a name ending in .svg or .png",
                path.display()
            )),
        }
    }
}

/// The command line's plot file: a path whose extension is `.svg` or `.png`, checked
/// before a run starts.
pub fn plot_file(arg: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(arg);
    Format::of(&path)?;
    Ok(path)
}

/// Writes the plot to `path`, as SVG or PNG by its extension.
pub fn write(path: &Path, plot: &RunPlot) -> Result<()> {
    let format = Format::of(path).map_err(|e| anyhow!(e))?;
    register_font()?;
    let size = if plot.frames.len() > 1 {
        (MAP_PX + SERIES_PX, MAP_PX)
    } else {
        (MAP_PX, MAP_PX)
    };
    match format {
        Format::Svg => draw(SVGBackend::new(path, size).into_drawing_area(), plot),
        Format::Png => draw(BitMapBackend::new(path, size).into_drawing_area(), plot),
    }
}

/// The map, and beside it the time panels of a run.
fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, plot: &RunPlot) -> Result<()> {
    root.fill(&WHITE).map_err(err)?;
    if plot.frames.len() > 1 {
        let (map, column) = root.split_horizontally(MAP_PX);
        tracks::draw(&map, plot)?;
        series::draw(&column, plot)?;
    } else {
        tracks::draw(&root, plot)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Makes [`FONT`] plotters' "sans-serif", once a process.
fn register_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(anyhow!("the plots' built-in font does not load"))
    }
}

/// A chart's legend, in its upper right corner.
fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
) -> Result<()> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    Ok(())
}

/// A plotters drawing error as an anyhow error.
fn err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> anyhow::Error {
    anyhow!("drawing: {e}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_format_comes_from_the_extension() {
        assert_eq!(Format::of(Path::new("run.svg")), Ok(Format::Svg));
        assert_eq!(Format::of(Path::new("a/b/RUN.PNG")), Ok(Format::Png));
        for bad in ["run", "run.jpg", "svg"] {
            let e = plot_file(bad).unwrap_err();
            assert!(e.contains(bad) && e.contains(".svg or .png"), "{e}");
        }
    }

    #[test]
    fn the_built_in_font_loads() {
        register_font().unwrap();
    }
}
