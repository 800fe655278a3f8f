//! `shatter simulate`: one run, its observables to stdout (JSON or a short summary),
//! and optionally pictures of the crack pattern and of the deformed disc, and the run
//! as a time series for ParaView and OVITO (`--vtk`). With `--key` it replays a stored
//! job: the parameters come from the database, everything else is as for a new run.

use std::path::PathBuf;

use anyhow::{bail, Context};

use shatter::campaign::job_key;
use shatter::report::{pictures, vtk};
use shatter::sim::{self, Params, RunOptions, MODEL_VERSION};
use shatter::store::Store;

/// Steps between two `--vtk` frames unless `--vtk-every` says otherwise.
const DEFAULT_VTK_EVERY: u64 = 100;

/// Arguments of `shatter simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Disc radius R, cm [default: 30].
    #[arg(long, allow_negative_numbers = true)]
    radius: Option<f64>,
    /// Impact speed v0, cm/s [default: 250].
    #[arg(long, allow_negative_numbers = true, alias = "velocity")]
    v0: Option<f64>,
    /// Impact angle to the horizontal, degrees, in (0, 90] [default: 90].
    #[arg(long, allow_negative_numbers = true)]
    theta: Option<f64>,
    /// Seed of the random lattice, an integer >= 0 [default: 1].
    #[arg(long, allow_negative_numbers = true, value_parser = parse_seed)]
    seed: Option<u64>,
    /// Set any parameter, e.g. `--set eps_th=0.004` (repeatable; `shatter params`
    /// lists the keys with units, defaults and ranges).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Accept a time step above the stability bound.
    #[arg(long)]
    force: bool,
    /// Replay the stored job with this key (a unique prefix is enough, as in git):
    /// its parameters come from the database.
    #[arg(long, value_name = "KEY", conflicts_with_all = ["radius", "v0", "theta", "seed", "set", "force"])]
    key: Option<String>,
    /// The database of --key [default: shatter.sqlite].
    #[arg(long, value_name = "FILE", requires = "key")]
    db: Option<PathBuf>,
    /// Print one JSON object with every observable.
    #[arg(long)]
    json: bool,
    /// Draw the disc reassembled (fragments coloured, cracks drawn) into this SVG.
    #[arg(long, value_name = "FILE.svg")]
    picture: Option<PathBuf>,
    /// Times, s, at which to draw the deformed disc (needs --picture-dir).
    #[arg(long, value_delimiter = ',', value_name = "T1,T2,...")]
    snapshots: Vec<f64>,
    /// Folder for the snapshot pictures.
    #[arg(long, value_name = "DIR")]
    picture_dir: Option<PathBuf>,
    /// Write the run as a time series into this folder: `run.pvd` (open it in
    /// ParaView) over per-frame VTK files of the polygons and beams and the plate,
    /// and `run.xyz` (extended XYZ, for OVITO).
    #[arg(long, value_name = "DIR")]
    vtk: Option<PathBuf>,
    /// Steps between two --vtk frames (the first and the last step always are
    /// frames) [default: 100].
    #[arg(long, value_name = "N", requires = "vtk", value_parser = clap::value_parser!(u64).range(1..))]
    vtk_every: Option<u64>,
    /// Threads for this one run's force loops; the results are bit for bit the same
    /// for every count [default: 1].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    threads: Option<u32>,
}

/// A seed: an integer in 0..=2^64-1; a negative one gets a clear refusal rather
/// than clap's "unexpected argument".
fn parse_seed(s: &str) -> Result<u64, String> {
    match s.trim().parse::<i128>() {
        Ok(n) if n < 0 => Err(format!("must be zero or positive, got {n}")),
        Ok(n) => u64::try_from(n).map_err(|_| format!("must be at most {}, got {n}", u64::MAX)),
        Err(_) => Err(format!("{s:?} is not an integer")),
    }
}

/// The parameters of stored job `prefix` in `db`, with a warning on stderr when this
/// binary would not make the same experiment of them.
fn replay_params(prefix: &str, db: &std::path::Path) -> anyhow::Result<Params> {
    let store = Store::open_read_only(db)?;
    let key = store.resolve_key(prefix)?;
    let job = store.job(&key)?;
    if job.model_version != MODEL_VERSION {
        eprintln!(
            "warning: job {key} was made by model version {}; this binary implements model version {MODEL_VERSION}, so its results may differ from the stored ones",
            job.model_version
        );
    } else if job_key(&job.params) != key {
        eprintln!(
            "warning: the stored parameters of job {key} hash to another key ({}): they were changed after the job was registered",
            job_key(&job.params)
        );
    }
    if store.is_lean(&key)? {
        eprintln!(
            "note: job {key} is stored without its broken beams and time series (a lean export left them out); this replay recomputes them"
        );
    }
    job.params
        .validate()
        .with_context(|| format!("{}: job {key}", db.display()))?;
    Ok(job.params)
}

/// Resolves the parameters of a `simulate` command line.
fn resolve(args: &Args) -> anyhow::Result<Params> {
    let mut p = Params::default();
    for kv in &args.set {
        let Some((k, v)) = kv.split_once('=') else {
            bail!("--set {kv:?}: expected KEY=VALUE");
        };
        p.set(k.trim(), v.trim())
            .with_context(|| format!("--set {kv}"))?;
    }
    if let Some(r) = args.radius {
        p.radius = r;
    }
    if let Some(v) = args.v0 {
        p.v0 = v;
    }
    if let Some(t) = args.theta {
        p.theta = t;
    }
    if let Some(s) = args.seed {
        p.seed = s;
    }
    if args.force {
        p.force = true;
    }
    p.validate()?;
    Ok(p)
}

/// Runs `shatter simulate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let params = match &args.key {
        Some(prefix) => {
            let db = args
                .db
                .clone()
                .unwrap_or_else(|| PathBuf::from("shatter.sqlite"));
            replay_params(prefix, &db)?
        }
        None => resolve(&args)?,
    };
    if !args.snapshots.is_empty() && args.picture_dir.is_none() {
        bail!("--snapshots needs --picture-dir DIR");
    }
    if let Some(t) = args
        .snapshots
        .iter()
        .find(|t| !(t.is_finite() && **t >= 0.0))
    {
        bail!("--snapshots: {t} is not a time >= 0 s");
    }
    // Every output place is checked before the run, not after it.
    if let Some(f) = &args.picture {
        super::check_output_file(f, "--picture")?;
    }
    if let Some(d) = &args.picture_dir {
        super::prepare_output_dir(d, "--picture-dir")?;
    }
    if let Some(d) = &args.vtk {
        super::prepare_output_dir(d, "--vtk")?;
    }
    let disc = if args.picture.is_some() || args.picture_dir.is_some() || args.vtk.is_some() {
        Some(sim::Disc::build(&params)?)
    } else {
        None
    };
    let mut frames = match (&args.vtk, &disc) {
        (Some(dir), Some(disc)) => Some(
            vtk::FrameWriter::create(dir, disc.clone())
                .with_context(|| format!("--vtk {}", dir.display()))?,
        ),
        _ => None,
    };
    let every = args.vtk_every.unwrap_or(DEFAULT_VTK_EVERY);
    let opts = RunOptions {
        snapshots: args.snapshots.clone(),
        frame_every: if frames.is_some() { every } else { 0 },
        threads: args.threads.map_or(1, |n| n as usize),
    };
    // The hook only writes files; the first failure stops the writing, not the run.
    let mut frame_error = None;
    let result = sim::simulate_frames(&params, &opts, &mut |s, breaks| {
        if let (Some(w), None) = (frames.as_mut(), &frame_error) {
            if let Err(e) = w.frame(s, breaks) {
                frame_error = Some(e);
            }
        }
    })?;
    if let Some(e) = frame_error {
        return Err(e).context("--vtk: writing a frame");
    }
    if let Some(w) = frames {
        let s = w.finish().context("--vtk: finishing")?;
        eprintln!(
            "wrote {}: {} frames, every {every} steps ({} files, {:.1} MB)",
            s.pvd.display(),
            s.frames,
            s.files,
            s.bytes as f64 / 1e6
        );
    }
    if let (Some(path), Some(disc)) = (&args.picture, &disc) {
        let svg = pictures::reassembled(disc, &result.polygon_fragment, &result.breaks, &params);
        std::fs::write(path, svg).with_context(|| format!("writing {}", path.display()))?;
    }
    if let (Some(dir), Some(disc)) = (&args.picture_dir, &disc) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for s in &result.snapshots {
            let path = dir.join(format!("snapshot-{:.6}.svg", s.t));
            let svg = pictures::snapshot(disc, s);
            std::fs::write(&path, svg).with_context(|| format!("writing {}", path.display()))?;
        }
    }
    if args.json {
        println!("{}", serde_json::to_string(&result)?);
    } else {
        let r = &result;
        println!(
            "R = {} cm, v0 = {} cm/s, theta = {} deg, seed = {}",
            params.radius, params.v0, params.theta, params.seed
        );
        println!(
            "{} polygons, {} beams; {} broken (d = {:.4})",
            r.n_polygons, r.n_beams, r.n_broken, r.damage_ratio
        );
        println!(
            "{} {}; m_max/m_tot = {:.4}, m_2nd/m_tot = {:.4}, M2/M1 = {:.4} g",
            r.n_fragments,
            if r.n_fragments == 1 {
                "fragment"
            } else {
                "fragments"
            },
            r.m_max / r.m_total,
            r.m_2nd / r.m_total,
            r.m_avg
        );
        println!(
            "E0 = {:.4e} erg, E_k final / E0 = {:.4}; plate force max {:.4e} dyn at t = {:.4e} s",
            r.e0,
            r.e_kinetic_final / r.e0,
            r.plate_force_max,
            r.t_plate_force_max
        );
        println!(
            "{} steps of dt = {:.3e} s to t = {:.4e} s ({}); {:.2} s wall, {:.3e} polygon-steps/s",
            r.steps,
            r.dt,
            r.t_end,
            r.stop_reason.as_str(),
            r.wall_seconds,
            r.polygon_steps_per_second
        );
    }
    Ok(())
}
