//! `soilbin predict --model MODEL.json (--points POINTS.csv | --catalog DIR [--batch NAME...])
//! --out PRED.csv`: flags → `soilbin_workflow::predict::PredictSettings` →
//! `soilbin_workflow::predict::run` → print what was predicted and what could not be.

use anyhow::Result;
use soilbin_workflow::predict::{PointsSource, PredictSettings, run as run_predict};
use std::path::PathBuf;
use std::process::ExitCode;

/// Flags of `soilbin predict`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples, from a soilbin checkout (its datasets/ holds the example model and points):\n  \
    soilbin predict --model datasets/predict/lunar-model.json --points datasets/predict/points.csv --out pred.csv\n  \
    soilbin predict --model fit.json --catalog catalog/ --batch 2011-05-natural --out pred.csv"
)]
pub struct Args {
    /// Model file (JSON): soils per state, stress distribution, effects, optional corrections
    /// (`soilbin schema model`); a fit file is a model file.
    #[arg(long)]
    pub model: PathBuf,
    /// Operating points (CSV): radius_m,width_m,shape,edge_radius_m,lug_count,lug_height_m,soil_state,load_N,slip,speed_mm_s
    /// (lengths in m, load in N, speed in mm/s; optional lug_thickness_m).
    #[arg(long, required_unless_present = "catalog", conflicts_with = "catalog")]
    pub points: Option<PathBuf>,
    /// Catalog folder: predict every run at its measured load, slip and speed, measured beside
    /// predicted.
    #[arg(long)]
    pub catalog: Option<PathBuf>,
    /// Only the runs of these batches (with --catalog; default all).
    #[arg(long, requires = "catalog")]
    pub batch: Vec<String>,
    /// Predictions (CSV) to write: the input columns (or the run's covariates and measured
    /// values) plus the predicted quantities. Must not be an input file.
    #[arg(long)]
    pub out: PathBuf,
    /// Level of the prediction intervals written with a fit file (`<quantity>_lo`/`_hi`
    /// columns): between 0 and 1.
    #[arg(long, default_value_t = 0.95)]
    pub level: f64,
    /// Gravity to predict at, m/s² (e.g. 1.62 for the Moon; default the model file's
    /// gravity_m_s2, else 9.81). Reece soils take γ = ρ·g at it; a Bekker soil needs the
    /// file's gravity_m_s2 and is converted (kc held, kphi scaled by g/g_measured).
    #[arg(long)]
    pub gravity: Option<f64>,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let points = match (args.points, args.catalog) {
        (Some(p), _) => PointsSource::File(p),
        (None, Some(dir)) => PointsSource::Catalog {
            dir,
            batches: args.batch,
        },
        (None, None) => anyhow::bail!("expected --points or --catalog"),
    };
    let settings = PredictSettings {
        model: args.model,
        points,
        out: args.out,
        level: args.level,
        gravity_m_s2: args.gravity,
    };
    let run = run_predict(&settings)?;
    eprintln!(
        "predicted {} of {} {} into {}",
        run.rows - run.failed.len(),
        run.rows,
        if run.catalog { "runs" } else { "points" },
        settings.out.display()
    );
    if let Some(g) = &run.gravity {
        eprintln!("gravity: {g}");
    }
    match &run.intervals {
        Some(basis) => eprintln!("intervals: {basis}"),
        None => eprintln!(
            "intervals: none (the model file has no fit record; a fit file from soilbin fit has them)"
        ),
    }
    if !run.failed.is_empty() {
        eprintln!(
            "warning: {} could not be predicted (their status column says why; their predicted cells are empty):",
            run.failed.len()
        );
        for f in &run.failed {
            eprintln!("  {f}");
        }
    }
    if !run.extrapolated.is_empty() {
        eprintln!(
            "warning: {} of {} lie outside the operating points the fit's runs covered (extrapolated):",
            run.extrapolated.len(),
            run.rows
        );
        for e in &run.extrapolated {
            eprintln!("  {e}");
        }
    }
    Ok(ExitCode::SUCCESS)
}
