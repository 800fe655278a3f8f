//! `shatter slurm SPEC --tasks N`: writes a Slurm job array for a campaign, and with
//! `--submit` submits it (docs/ARCHITECTURE.md "Scale-out"). Into DIR (default
//! `slurm/<campaign>/`) go `array.sbatch`, whose task k runs `shatter run SPEC --shard
//! k/N --db DIR/shards/k.sqlite`, `merge.sbatch`, which runs `shatter merge
//! DIR/shards/*.sqlite --into FILE` once the array has ended (`afterany`), and
//! `submit.sh`, which submits both. Every path in the scripts is absolute (this
//! binary, the spec, DIR, FILE), so they run from any directory on a shared file
//! system. A task killed half way loses only its unfinished jobs: its shard holds the
//! finished ones, which the merge takes; submitting again resumes the shards. A task
//! skips only the jobs its own shard database has done: after `shatter refine` on
//! FILE, submitting with the same DIR runs only the refined jobs, while a new DIR runs
//! the done ones again (it says so).

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context};

use shatter::campaign;
use shatter::store::{JobState, Store};

/// Arguments of `shatter slurm`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The campaign spec (TOML, or JSON by extension).
    pub spec: PathBuf,
    /// Number of array tasks: the campaign is split into this many shards.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub tasks: u32,
    /// The database the shards are merged into.
    #[arg(long, value_name = "FILE", default_value = "shatter.sqlite")]
    pub db: PathBuf,
    /// Where the scripts, shard databases and logs go (default: slurm/<campaign>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Slurm partition(s) to submit to (default: the cluster's default).
    #[arg(long, value_name = "P", value_parser = parse_partition)]
    pub partition: Option<String>,
    /// Time limit of each task and of the merge, in Slurm's format (e.g. 30, 2:00:00, 1-12).
    #[arg(long, value_name = "T", value_parser = parse_time)]
    pub time: Option<String>,
    /// CPUs per task; each task runs that many worker threads.
    #[arg(long, value_name = "C", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub cpus_per_task: u32,
    /// Slurm account to charge (`#SBATCH --account`).
    #[arg(long, value_name = "A", value_parser = parse_word)]
    pub account: Option<String>,
    /// Quality of service (`#SBATCH --qos`).
    #[arg(long, value_name = "Q", value_parser = parse_word)]
    pub qos: Option<String>,
    /// Memory per task, in Slurm's format (`#SBATCH --mem`, e.g. 4G).
    #[arg(long, value_name = "M", value_parser = parse_word)]
    pub mem: Option<String>,
    /// Any other sbatch option for both scripts, as `--name=value` (repeatable), e.g.
    /// `--sbatch-arg=--constraint=avx2`.
    #[arg(long, value_name = "--OPT=VALUE", value_parser = parse_sbatch_arg, allow_hyphen_values = true)]
    pub sbatch_arg: Vec<String>,
    /// Submit the array and the merge with `sbatch` and print their job ids.
    #[arg(long)]
    pub submit: bool,
}

/// What the scripts need, resolved: every path absolute.
#[derive(Debug, Clone, PartialEq)]
struct Plan {
    /// Campaign name.
    name: String,
    /// Number of array tasks.
    tasks: u32,
    /// CPUs (and worker threads) per task.
    cpus: u32,
    /// `--partition`, checked.
    partition: Option<String>,
    /// `--time`, checked.
    time: Option<String>,
    /// Further `#SBATCH` options (`--account=...`, ...), checked.
    extra: Vec<String>,
    /// This `shatter` binary.
    bin: PathBuf,
    /// The spec file.
    spec: PathBuf,
    /// The output directory.
    out: PathBuf,
    /// The database to merge into.
    db: PathBuf,
}

/// Runs `shatter slurm`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut campaign = campaign::load(&args.spec)?;
    let name = campaign.spec.name.clone();
    let absolute = |p: &Path, what: &str| {
        std::path::absolute(p).with_context(|| format!("{what} {}: resolving", p.display()))
    };
    let db = absolute(&args.db, "--db")?;
    // Jobs of the campaign done in --db already (a resubmission after `shatter refine`).
    let mut done_in_db = 0;
    if let Some(parent) = db.parent().filter(|p| !p.is_dir()) {
        bail!(
            "--db {}: directory {} does not exist (the merge would fail after the run)",
            db.display(),
            parent.display()
        );
    }
    if db.exists() {
        // A name taken by another model would make the merge fail after the whole run.
        let mut store = Store::open_read_only(&db)?;
        store
            .check_campaign(&campaign)
            .with_context(|| format!("{}: checking campaign `{name}`", db.display()))?;
        // The velocities `shatter refine` added there are part of the campaign; the
        // shard databases get them below, so that every task expands the same jobs.
        campaign = super::with_refinements(campaign, &store)?;
        let keys: Vec<String> = campaign.jobs.iter().map(|j| j.key.clone()).collect();
        done_in_db = store
            .states(&keys)?
            .values()
            .filter(|s| **s == JobState::Done)
            .count();
    }
    let out = absolute(
        &args
            .out
            .clone()
            .unwrap_or_else(|| Path::new("slurm").join(&name)),
        "--out",
    )?;
    let plan = Plan {
        tasks: args.tasks,
        cpus: args.cpus_per_task,
        partition: args.partition.clone(),
        time: args.time.clone(),
        extra: args
            .account
            .iter()
            .map(|a| format!("--account={a}"))
            .chain(args.qos.iter().map(|q| format!("--qos={q}")))
            .chain(args.mem.iter().map(|m| format!("--mem={m}")))
            .chain(args.sbatch_arg.iter().cloned())
            .collect(),
        // The tasks run a copy of this binary in --out, so that rebuilding the
        // checkout while they wait does not change what they run.
        bin: out.join("shatter"),
        spec: args
            .spec
            .canonicalize()
            .with_context(|| format!("{}: resolving", args.spec.display()))?,
        out,
        db,
        name,
    };
    plan.check_paths()?;
    std::fs::create_dir_all(&plan.out)
        .with_context(|| format!("--out {}: creating the folder", plan.out.display()))?;
    let me = std::env::current_exe()
        .and_then(|p| p.canonicalize())
        .context("finding this shatter binary")?;
    copy_binary(&me, &plan.bin)?;

    // The same balanced partition that `run --shard K/N` makes.
    let shard_of = campaign::campaign_shards(&campaign.jobs, plan.tasks);
    let mut per_task = vec![0usize; plan.tasks as usize];
    let mut cost = vec![0.0f64; plan.tasks as usize];
    for (job, &k) in campaign.jobs.iter().zip(&shard_of) {
        per_task[k as usize - 1] += 1;
        cost[k as usize - 1] += campaign::job_cost(job);
    }
    let (lo, hi) = (
        per_task.iter().min().copied().unwrap_or(0),
        per_task.iter().max().copied().unwrap_or(0),
    );
    let (cost_lo, cost_hi) = cost
        .iter()
        .fold((f64::MAX, 0.0f64), |(a, b), &c| (a.min(c), b.max(c)));
    let existing = plan.write()?;
    if !campaign.refinements.is_empty() {
        // Each task's database holds the refined velocities before the task starts.
        let axis = campaign::Axis::of(&campaign.spec.sweep.velocity);
        for k in 1..=plan.tasks {
            let path = plan.shards_dir().join(format!("{k}.sqlite"));
            let mut shard = Store::open(&path)?;
            shard
                .add_refinements(&plan.name, axis, &campaign.refinements)
                .with_context(|| format!("{}: writing the refined velocities", path.display()))?;
        }
        let rounds = campaign
            .refinements
            .iter()
            .map(|r| r.round)
            .max()
            .unwrap_or(0);
        println!(
            "{} refined velocities ({} round(s) of `shatter refine` in {}) are part of the campaign: {} of its jobs; each round is balanced over the tasks on its own, so a shard database from an earlier submission keeps its jobs",
            campaign.refinements.len(),
            rounds,
            plan.db.display(),
            campaign.jobs.len() - campaign.spec_jobs()
        );
    }
    println!(
        "campaign {}: {} jobs in {} task(s) ({lo} to {hi} per task, balanced by expected cost R^3: the costliest task {:.0} % above the cheapest), {} CPU(s) each",
        plan.name,
        campaign.jobs.len(),
        plan.tasks,
        if cost_lo > 0.0 { 100.0 * (cost_hi / cost_lo - 1.0) } else { 0.0 },
        plan.cpus
    );
    println!(
        "the tasks run {}, a copy of this binary (rebuilding the checkout does not change what they run)",
        plan.bin.display()
    );
    if lo == 0 {
        println!("note: some tasks have no jobs (more tasks than jobs, or an uneven split)");
    }
    if existing > 0 {
        println!(
            "note: {existing} shard database(s) from an earlier submission in {}: their finished jobs are kept",
            plan.shards_dir().display()
        );
    }
    if let Some(note) = rerun_note(done_in_db, existing, &plan) {
        println!("{note}");
    }
    let (array, merge, submit) = plan.script_paths();
    println!(
        "wrote {}, {} and {}",
        array.display(),
        merge.display(),
        submit.display()
    );
    if !args.submit {
        println!(
            "submit with {} (or `shatter slurm ... --submit`); the merge writes {}",
            submit.display(),
            plan.db.display()
        );
        return Ok(());
    }
    let array_id = sbatch(&[], &array)?;
    let merge_id = sbatch(&[format!("--dependency=afterany:{array_id}")], &merge)
        .with_context(|| {
            format!("array job {array_id} was submitted, its merge was not (scancel {array_id}, or submit {} by hand with --dependency=afterany:{array_id})", merge.display())
        })?;
    println!(
        "submitted array job {array_id} ({} tasks) and merge job {merge_id} (after the array); logs in {}",
        plan.tasks,
        plan.logs_dir().display()
    );
    Ok(())
}

/// The warning that the tasks will run again the `done` jobs that --db holds: a task
/// skips only what its own shard database has done, and there are none (`existing`)
/// in DIR/shards, as when DIR is not the --out of the earlier submission.
fn rerun_note(done: usize, existing: usize, plan: &Plan) -> Option<String> {
    (done > 0 && existing == 0).then(|| {
        format!(
            "note: {done} job(s) of the campaign are done in {} but {} holds no shard database: the tasks run them again (the merge keeps the results already there); to run only the rest, pass the --out of the submission that ran them",
            plan.db.display(),
            plan.shards_dir().display()
        )
    })
}

impl Plan {
    fn shards_dir(&self) -> PathBuf {
        self.out.join("shards")
    }

    fn logs_dir(&self) -> PathBuf {
        self.out.join("logs")
    }

    /// `array.sbatch`, `merge.sbatch`, `submit.sh`.
    fn script_paths(&self) -> (PathBuf, PathBuf, PathBuf) {
        (
            self.out.join("array.sbatch"),
            self.out.join("merge.sbatch"),
            self.out.join("submit.sh"),
        )
    }

    /// Refuses paths the scripts cannot carry: non-UTF-8 or control characters
    /// anywhere, and in DIR (which
    /// appears in `#SBATCH --output=`, where Slurm takes no quoting) white space,
    /// quotes, backslashes and `%`.
    fn check_paths(&self) -> anyhow::Result<()> {
        for (what, p) in [
            ("the shatter binary", &self.bin),
            ("the spec", &self.spec),
            ("--out", &self.out),
            ("--db", &self.db),
        ] {
            match p.to_str() {
                None => bail!("{what} {}: the path is not UTF-8", p.display()),
                Some(s) if s.chars().any(char::is_control) => {
                    bail!("{what} {s:?}: the path contains control characters")
                }
                Some(_) => {}
            }
        }
        let out = self.out.to_string_lossy();
        if let Some(c) = out
            .chars()
            .find(|c| c.is_whitespace() || c.is_control() || "%\"'\\".contains(*c))
        {
            bail!(
                "--out {out}: contains {c:?}, which an #SBATCH line cannot carry; choose another directory"
            );
        }
        Ok(())
    }

    /// The `#SBATCH` lines common to both scripts.
    fn sbatch_options(&self) -> String {
        let mut s = String::new();
        if let Some(p) = &self.partition {
            s.push_str(&format!("#SBATCH --partition={p}\n"));
        }
        if let Some(t) = &self.time {
            s.push_str(&format!("#SBATCH --time={t}\n"));
        }
        for o in &self.extra {
            s.push_str(&format!("#SBATCH {o}\n"));
        }
        s
    }

    fn array_script(&self) -> String {
        let n = self.tasks;
        format!(
            "#!/bin/bash\n\
             # Written by `shatter slurm` for campaign {name}: task k of {n} runs shard k/{n}\n\
             # into its own database; merge.sbatch folds them into {db}.\n\
             #SBATCH --job-name=shatter-{name}\n\
             #SBATCH --array=1-{n}\n\
             #SBATCH --ntasks=1\n\
             #SBATCH --cpus-per-task={cpus}\n\
             {opts}\
             #SBATCH --output={logs}/task-%A_%a.out\n\
             set -euo pipefail\n\
             k=${{SLURM_ARRAY_TASK_ID:?not run as a Slurm array task}}\n\
             exec {bin} run {spec} --shard \"$k/{n}\" --db {shards}/\"$k\".sqlite --jobs {cpus}\n",
            name = self.name,
            db = self.db.display(),
            cpus = self.cpus,
            opts = self.sbatch_options(),
            logs = self.logs_dir().display(),
            bin = sh_quote(&self.bin),
            spec = sh_quote(&self.spec),
            shards = sh_quote(&self.shards_dir()),
        )
    }

    fn merge_script(&self) -> String {
        format!(
            "#!/bin/bash\n\
             # Written by `shatter slurm` for campaign {name}: after the array (afterany),\n\
             # folds the shard databases of its tasks into {db_text}.\n\
             #SBATCH --job-name=shatter-{name}-merge\n\
             #SBATCH --ntasks=1\n\
             #SBATCH --cpus-per-task=1\n\
             {opts}\
             #SBATCH --output={logs}/merge-%j.out\n\
             set -euo pipefail\n\
             shopt -s nullglob\n\
             shards=({shards}/*.sqlite)\n\
             echo \"merging ${{#shards[@]}} of {n} shard database(s)\"\n\
             if [ \"${{#shards[@]}}\" -eq 0 ]; then\n\
             \x20 echo \"error: no shard databases in \"{shards} >&2\n\
             \x20 exit 1\n\
             fi\n\
             exec {bin} merge \"${{shards[@]}}\" --into {db}\n",
            name = self.name,
            n = self.tasks,
            db_text = self.db.display(),
            opts = self.sbatch_options(),
            logs = self.logs_dir().display(),
            bin = sh_quote(&self.bin),
            shards = sh_quote(&self.shards_dir()),
            db = sh_quote(&self.db),
        )
    }

    fn submit_script(&self) -> String {
        let (array, merge, _) = self.script_paths();
        format!(
            "#!/bin/bash\n\
             # Written by `shatter slurm` for campaign {name}: submits the array, then the\n\
             # merge to run after it (whatever the tasks' outcome).\n\
             set -euo pipefail\n\
             array=$(sbatch --parsable {array})\n\
             array=${{array%%;*}}\n\
             merge=$(sbatch --parsable --dependency=afterany:\"$array\" {merge})\n\
             merge=${{merge%%;*}}\n\
             echo \"array job id: $array\"\n\
             echo \"merge job id: $merge\"\n",
            name = self.name,
            array = sh_quote(&array),
            merge = sh_quote(&merge),
        )
    }

    /// Creates DIR, DIR/shards and DIR/logs and writes the scripts. Returns how many
    /// shard databases DIR/shards already holds.
    fn write(&self) -> anyhow::Result<usize> {
        for dir in [self.shards_dir(), self.logs_dir()] {
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("{}: creating the directory", dir.display()))?;
        }
        let (array, merge, submit) = self.script_paths();
        for (path, text) in [
            (&array, self.array_script()),
            (&merge, self.merge_script()),
            (&submit, self.submit_script()),
        ] {
            std::fs::write(path, text).with_context(|| format!("{}: writing", path.display()))?;
            make_executable(path)?;
        }
        let existing = std::fs::read_dir(self.shards_dir())
            .with_context(|| format!("{}: reading", self.shards_dir().display()))?
            .filter_map(Result::ok)
            .filter(|e| e.path().extension().is_some_and(|x| x == "sqlite"))
            .count();
        Ok(existing)
    }
}

#[cfg(unix)]
fn make_executable(path: &Path) -> anyhow::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755))
        .with_context(|| format!("{}: making it executable", path.display()))
}

#[cfg(not(unix))]
fn make_executable(_path: &Path) -> anyhow::Result<()> {
    Ok(())
}

/// Runs `sbatch --parsable EXTRA... SCRIPT` and returns the job id it prints.
fn sbatch(extra: &[String], script: &Path) -> anyhow::Result<String> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .args(extra)
        .arg(script)
        .output()
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                anyhow::anyhow!(
                    "sbatch not found on PATH: submit from a Slurm login node, or run {} there",
                    script.with_file_name("submit.sh").display()
                )
            } else {
                anyhow::anyhow!("running sbatch: {e}")
            }
        })?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        let stderr = String::from_utf8_lossy(&out.stderr);
        let why = stderr
            .lines()
            .chain(stdout.lines())
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .collect::<Vec<_>>()
            .join("; ");
        bail!("sbatch {} failed ({}): {why}", script.display(), out.status);
    }
    parse_job_id(&stdout)
        .with_context(|| format!("sbatch {}: unexpected output {stdout:?}", script.display()))
}

/// The job id of `sbatch --parsable` output: `ID` or `ID;CLUSTER`.
fn parse_job_id(out: &str) -> Option<String> {
    let id = out.trim().split(';').next()?.trim();
    (!id.is_empty() && id.bytes().all(|b| b.is_ascii_digit())).then(|| id.to_string())
}

/// `--partition`: one or more comma-separated names of `A-Z a-z 0-9 _ . -`.
/// One value of an `#SBATCH` option: printable, without white space or quotes.
fn parse_word(s: &str) -> Result<String, String> {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_graphic() && !"\"'\\`$".contains(c))
    {
        Ok(s.to_string())
    } else {
        Err("expected one word of printable characters, without white space, quotes, `$` or backslashes".into())
    }
}

/// A whole sbatch option, `--name=value` or `--flag`.
fn parse_sbatch_arg(s: &str) -> Result<String, String> {
    let name = s
        .strip_prefix("--")
        .map(|r| r.split('=').next().unwrap_or(""))
        .unwrap_or("");
    if name.is_empty() || !name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-') {
        return Err(format!(
            "{s:?}: expected an sbatch option such as --constraint=avx2"
        ));
    }
    if [
        "array",
        "output",
        "error",
        "job-name",
        "dependency",
        "cpus-per-task",
        "ntasks",
    ]
    .contains(&name)
    {
        return Err(format!("{s:?}: `shatter slurm` sets --{name} itself"));
    }
    parse_word(s)
}

fn parse_partition(s: &str) -> Result<String, String> {
    let ok = |p: &str| {
        !p.is_empty()
            && p.bytes()
                .all(|b| b.is_ascii_alphanumeric() || b"_.-".contains(&b))
    };
    if s.split(',').all(ok) {
        Ok(s.to_string())
    } else {
        Err("expected partition name(s) of A-Z a-z 0-9 _ . - separated by commas".into())
    }
}

/// `--time`: Slurm's `minutes`, `MM:SS`, `HH:MM:SS`, `D-HH`, `D-HH:MM`, `D-HH:MM:SS`,
/// or `UNLIMITED`.
fn parse_time(s: &str) -> Result<String, String> {
    let err = || {
        format!("{s:?} is not a Slurm time limit (minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS or UNLIMITED)")
    };
    if s.eq_ignore_ascii_case("unlimited") || s.eq_ignore_ascii_case("infinite") {
        return Ok(s.to_string());
    }
    let number = |x: &str| !x.is_empty() && x.bytes().all(|b| b.is_ascii_digit());
    let (days, rest) = match s.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, s),
    };
    let parts: Vec<&str> = rest.split(':').collect();
    let fits = match days {
        Some(d) => number(d) && (1..=3).contains(&parts.len()),
        None => (1..=3).contains(&parts.len()),
    };
    if fits && parts.iter().all(|p| number(p)) {
        Ok(s.to_string())
    } else {
        Err(err())
    }
}

/// Copies the binary `from` to `to` through a temporary file and a rename, so that a
/// task already running the old copy keeps it.
fn copy_binary(from: &Path, to: &Path) -> anyhow::Result<()> {
    if to.canonicalize().is_ok_and(|t| t == from) {
        return Ok(()); // run from the copy itself
    }
    let tmp = to.with_extension("tmp");
    std::fs::copy(from, &tmp)
        .with_context(|| format!("copying {} to {}", from.display(), tmp.display()))?;
    std::fs::rename(&tmp, to).with_context(|| format!("{}: writing", to.display()))?;
    make_executable(to)
}

/// `path` as one shell word (single-quoted).
fn sh_quote(path: &Path) -> String {
    format!("'{}'", path.to_string_lossy().replace('\'', "'\\''"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> Plan {
        Plan {
            name: "demo".into(),
            tasks: 4,
            cpus: 2,
            partition: Some("short".into()),
            time: Some("0:30:00".into()),
            extra: vec!["--account=phys".into(), "--constraint=avx2".into()],
            bin: "/opt/shatter/bin/shatter".into(),
            spec: "/home/u/it's here/demo.toml".into(),
            out: "/scratch/u/slurm/demo".into(),
            db: "/home/u/shatter.sqlite".into(),
        }
    }

    #[test]
    fn array_script_runs_shard_k_of_n_with_absolute_paths() {
        let s = plan().array_script();
        for want in [
            "#!/bin/bash\n",
            "#SBATCH --array=1-4\n",
            "#SBATCH --cpus-per-task=2\n",
            "#SBATCH --partition=short\n",
            "#SBATCH --time=0:30:00\n",
            "#SBATCH --account=phys\n#SBATCH --constraint=avx2\n",
            "#SBATCH --output=/scratch/u/slurm/demo/logs/task-%A_%a.out\n",
            "k=${SLURM_ARRAY_TASK_ID:?",
            "exec '/opt/shatter/bin/shatter' run '/home/u/it'\\''s here/demo.toml' --shard \"$k/4\" --db '/scratch/u/slurm/demo/shards'/\"$k\".sqlite --jobs 2\n",
        ] {
            assert!(s.contains(want), "{want:?} not in\n{s}");
        }
        // Slurm stops reading #SBATCH lines at the first command.
        let last_sbatch = s.rfind("#SBATCH").unwrap();
        assert!(last_sbatch < s.find("set -euo").unwrap(), "{s}");
    }

    #[test]
    fn merge_and_submit_scripts() {
        let p = Plan {
            partition: None,
            time: None,
            extra: vec![],
            ..plan()
        };
        let m = p.merge_script();
        assert!(!m.contains("--partition") && !m.contains("--time"), "{m}");
        assert!(
            m.contains("shards=('/scratch/u/slurm/demo/shards'/*.sqlite)\n"),
            "{m}"
        );
        assert!(m.contains("exec '/opt/shatter/bin/shatter' merge \"${shards[@]}\" --into '/home/u/shatter.sqlite'\n"), "{m}");
        let s = p.submit_script();
        assert!(
            s.contains("array=$(sbatch --parsable '/scratch/u/slurm/demo/array.sbatch')"),
            "{s}"
        );
        assert!(
            s.contains("--dependency=afterany:\"$array\" '/scratch/u/slurm/demo/merge.sbatch'"),
            "{s}"
        );
    }

    #[test]
    fn a_resubmission_without_the_earlier_shards_says_it_reruns_done_jobs() {
        let p = plan();
        let note = rerun_note(15, 0, &p).unwrap();
        assert!(
            note.starts_with("note: 15 job(s) of the campaign are done in /home/u/shatter.sqlite but /scratch/u/slurm/demo/shards holds no shard database"),
            "{note}"
        );
        // The earlier shard databases are there (they skip their done jobs), or
        // nothing is done yet.
        assert_eq!(rerun_note(15, 3, &p), None);
        assert_eq!(rerun_note(0, 0, &p), None);
    }

    #[test]
    fn scripts_are_valid_bash() {
        let dir = tempfile::tempdir().unwrap();
        let p = Plan {
            out: dir.path().join("out"),
            ..plan()
        };
        p.write().unwrap();
        let (a, m, s) = p.script_paths();
        for f in [a, m, s] {
            let st = Command::new("bash").arg("-n").arg(&f).status().unwrap();
            assert!(st.success(), "{}", f.display());
        }
    }

    #[test]
    fn out_dirs_that_sbatch_lines_cannot_carry_are_refused() {
        for bad in ["/a b/out", "/a%b", "/a\"b", "/a'b"] {
            let p = Plan {
                out: bad.into(),
                ..plan()
            };
            let e = p.check_paths().unwrap_err().to_string();
            assert!(e.starts_with(&format!("--out {bad}: contains")), "{e}");
        }
        plan().check_paths().unwrap();
    }

    #[test]
    fn option_values() {
        for ok in [
            "30",
            "30:00",
            "2:00:00",
            "1-12",
            "1-12:30",
            "1-12:30:00",
            "UNLIMITED",
        ] {
            assert_eq!(parse_time(ok).as_deref(), Ok(ok));
        }
        for bad in [
            "",
            "1h",
            "1:2:3:4",
            "-5",
            "1-",
            "a-1",
            "30; rm -rf /",
            "1 2",
        ] {
            assert!(parse_time(bad).is_err(), "{bad:?}");
        }
        for ok in ["debug", "gpu-a100,cpu_long", "p.1"] {
            assert!(parse_partition(ok).is_ok(), "{ok}");
        }
        for bad in ["", "a b", "a,", "x\n#SBATCH --mem=1", "$(x)"] {
            assert!(parse_partition(bad).is_err(), "{bad:?}");
        }
        assert_eq!(parse_job_id("123\n").as_deref(), Some("123"));
        assert_eq!(parse_job_id("123;cluster\n").as_deref(), Some("123"));
        assert_eq!(parse_job_id("Submitted batch job 5"), None);
        assert_eq!(parse_job_id(""), None);
    }
}
