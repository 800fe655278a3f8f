//! Reading one campaign's results back for the analysis: the campaign row, the job
//! counts per grid point, every finished run's observables (read by column name),
//! its fragments, a summary of its time series, the code versions, and for the few
//! jobs a report draws their whole series and broken beams. One query per table, no
//! per-row round trips; the keys of a subset travel as one JSON array. Of the time
//! series of every run only what the plate-timing table needs is read (the
//! kinetic-energy minimum and the contact interval, aggregated per run in SQL).

use std::collections::HashMap;

use rusqlite::{params, Connection};

use super::db::StoreError;
use super::export::SERIES_SUMMARY;
use crate::sim::Break;

/// Result alias of the reads.
type Result<T> = std::result::Result<T, StoreError>;

/// The campaign row.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignInfo {
    /// The campaign's name.
    pub name: String,
    /// Its description.
    pub description: String,
    /// The spec file it was registered from.
    pub spec_file: String,
    /// The database it was read from, as given (for the replay commands of the report).
    pub db: String,
}

/// One finished run of the campaign (observables as stored).
#[derive(Debug, Clone, PartialEq)]
pub struct RunRow {
    /// Job key.
    pub key: String,
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle to the horizontal (degrees).
    pub theta: f64,
    /// Impact speed v0 (cm/s).
    pub v0: f64,
    /// Normal speed v_n = v0 sin(theta) (cm/s).
    pub vn: f64,
    /// Lattice seed.
    pub seed: i64,
    /// Polygons of the disc.
    pub n_polygons: i64,
    /// Total mass (g).
    pub m_total: f64,
    /// Largest fragment mass (g).
    pub m_max: f64,
    /// Second-largest fragment mass (g).
    pub m_2nd: f64,
    /// Average fragment mass M2/M1 (g).
    pub m_avg: f64,
    /// Number of fragments.
    pub n_fragments: i64,
    /// Damage ratio d (dimensionless).
    pub damage_ratio: f64,
    /// Impact energy E0 (erg).
    pub e0: f64,
    /// Specific energy E0/m_tot (erg/g).
    pub specific_energy: f64,
    /// Plate force peak (dyn per cm of thickness).
    pub plate_force_max: f64,
    /// Time of the plate force peak (s).
    pub t_plate_force_max: f64,
    /// Kinetic energy at the end over E0 (dimensionless).
    pub e_kinetic_over_e0: f64,
    /// The refinement round that added the run's velocity to the campaign (0: the
    /// spec's own grid).
    pub round: i64,
}

impl RunRow {
    /// Typical polygon mass m_tot / N_polygons (g).
    pub fn unit_mass(&self) -> f64 {
        self.m_total / self.n_polygons.max(1) as f64
    }
}

/// Job counts by status at one grid point (R, theta, v0) of the campaign.
#[derive(Debug, Clone, PartialEq)]
pub struct GridStatus {
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle (degrees).
    pub theta: f64,
    /// Impact speed v0 (cm/s).
    pub v0: f64,
    /// Jobs (seeds) of the point.
    pub jobs: usize,
    /// Done jobs.
    pub done: usize,
    /// Pending jobs.
    pub pending: usize,
    /// Running jobs.
    pub running: usize,
    /// Failed jobs.
    pub failed: usize,
}

/// The job counts of grid points, summed: of a campaign or of one model point.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct JobTotals {
    /// Jobs.
    pub jobs: usize,
    /// Done jobs.
    pub done: usize,
    /// Pending jobs.
    pub pending: usize,
    /// Running jobs.
    pub running: usize,
    /// Failed jobs.
    pub failed: usize,
}

impl JobTotals {
    /// The sums over `grid`.
    pub fn of(grid: &[GridStatus]) -> JobTotals {
        grid.iter().fold(JobTotals::default(), |t, g| JobTotals {
            jobs: t.jobs + g.jobs,
            done: t.done + g.done,
            pending: t.pending + g.pending,
            running: t.running + g.running,
            failed: t.failed + g.failed,
        })
    }
}

/// How many finished runs one code version and model version made.
#[derive(Debug, Clone, PartialEq)]
pub struct VersionCount {
    /// `jobs.code_version` (`None` if not recorded).
    pub code_version: Option<String>,
    /// `jobs.model_version`.
    pub model_version: i64,
    /// Finished runs.
    pub runs: usize,
}

/// The fragments of one run, largest first.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunFragments {
    /// Masses (g).
    pub mass: Vec<f64>,
    /// Centre-of-mass velocity, x (cm/s).
    pub vx: Vec<f64>,
    /// Centre-of-mass velocity, y (cm/s).
    pub vy: Vec<f64>,
}

/// What the plate-timing table needs of one run's time series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeriesSummary {
    /// Samples stored.
    pub samples: usize,
    /// Time of the first sample (s).
    pub t_first: f64,
    /// Time of the last sample (s).
    pub t_last: f64,
    /// Smallest kinetic energy of the samples (erg).
    pub e_kinetic_min: f64,
    /// Time of the (first) sample with the smallest kinetic energy (s).
    pub t_e_kinetic_min: f64,
    /// Times of the first and the last sample with a positive plate force (s); `None`
    /// when no sample has one.
    pub contact: Option<(f64, f64)>,
}

impl SeriesSummary {
    /// Mean interval between samples (s); `None` for fewer than two samples.
    pub fn sample_interval(&self) -> Option<f64> {
        (self.samples > 1).then(|| (self.t_last - self.t_first) / (self.samples - 1) as f64)
    }
}

/// What the store holds of one campaign (or of the jobs of one model point of it).
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignRows {
    /// The campaign.
    pub info: CampaignInfo,
    /// Finished runs, ordered by (R, theta descending, v0, seed).
    pub runs: Vec<RunRow>,
    /// Fragments of each run (parallel to `runs`).
    pub fragments: Vec<RunFragments>,
    /// Time-series summary of each run (parallel to `runs`; `None`: no series stored).
    pub series: Vec<Option<SeriesSummary>>,
    /// Job counts per grid point (every point of the campaign), ordered.
    pub grid: Vec<GridStatus>,
    /// Code and model versions of the finished runs.
    pub versions: Vec<VersionCount>,
}

/// The JSON array of `keys` that the queries of a subset take (`None`: all jobs).
fn scope_list(keys: Option<&[String]>) -> Option<String> {
    keys.map(|k| serde_json::Value::from(k.to_vec()).to_string())
}

/// The campaign row of `name` (`None` if there is none); `db` names the database in
/// the report.
pub fn read_info(conn: &Connection, name: &str, db: &str) -> Result<Option<CampaignInfo>> {
    let mut stmt =
        conn.prepare("SELECT name, description, spec_file FROM campaigns WHERE name = ?1")?;
    let found = stmt
        .query_map([name], |r| {
            Ok(CampaignInfo {
                name: r.get("name")?,
                description: r.get("description")?,
                spec_file: r.get("spec_file")?,
                db: db.to_string(),
            })
        })?
        .next()
        .transpose()?;
    Ok(found)
}

/// The names of the campaigns in the database, sorted.
pub fn campaign_names(conn: &Connection) -> Result<Vec<String>> {
    let mut stmt = conn.prepare("SELECT name FROM campaigns ORDER BY name")?;
    let known = stmt
        .query_map([], |r| r.get::<_, String>("name"))?
        .collect::<rusqlite::Result<Vec<_>>>()?;
    Ok(known)
}

/// The job counts per grid point of the jobs `keys` of campaign `name` (all of its
/// jobs for `None`), ordered by (R, theta descending, v0).
pub fn read_grid(
    conn: &Connection,
    name: &str,
    keys: Option<&[String]>,
) -> Result<Vec<GridStatus>> {
    load_grid(conn, name, scope_list(keys).as_deref())
}

/// The finished runs of the jobs `keys` of campaign `name` (all for `None`) with their
/// fragments, series summaries and versions; `info` and `grid` as read before.
pub fn read_campaign(
    conn: &Connection,
    info: CampaignInfo,
    grid: Vec<GridStatus>,
    keys: Option<&[String]>,
) -> Result<CampaignRows> {
    let list = scope_list(keys);
    let scope = list.as_deref();
    let name = info.name.clone();
    let runs = load_runs(conn, &name, scope)?;
    let fragments = load_fragments(conn, &name, scope, &runs)?;
    let series = load_series_summaries(conn, &name, scope, &runs)?;
    let versions = load_versions(conn, &name, scope)?;
    Ok(CampaignRows {
        info,
        runs,
        fragments,
        series,
        grid,
        versions,
    })
}

fn load_grid(conn: &Connection, name: &str, scope: Option<&str>) -> Result<Vec<GridStatus>> {
    let mut stmt = conn.prepare(
        "SELECT j.radius AS radius, j.theta AS theta, j.v0 AS v0, COUNT(*) AS jobs,
                SUM(j.status = 'done') AS done, SUM(j.status = 'pending') AS pending,
                SUM(j.status = 'running') AS running, SUM(j.status = 'failed') AS failed
         FROM campaign_jobs cj JOIN jobs j ON j.key = cj.key
         WHERE cj.campaign = ?1 AND (?2 IS NULL OR cj.key IN (SELECT value FROM json_each(?2)))
         GROUP BY j.radius, j.theta, j.v0
         ORDER BY j.radius, j.theta DESC, j.v0",
    )?;
    let rows = stmt
        .query_map(params![name, scope], |r| {
            Ok(GridStatus {
                radius: r.get("radius")?,
                theta: r.get("theta")?,
                v0: r.get("v0")?,
                jobs: r.get::<_, i64>("jobs")? as usize,
                done: r.get::<_, i64>("done")? as usize,
                pending: r.get::<_, i64>("pending")? as usize,
                running: r.get::<_, i64>("running")? as usize,
                failed: r.get::<_, i64>("failed")? as usize,
            })
        })?
        .collect::<rusqlite::Result<Vec<_>>>()?;
    Ok(rows)
}

fn load_runs(conn: &Connection, name: &str, scope: Option<&str>) -> Result<Vec<RunRow>> {
    let mut stmt = conn.prepare(
        "SELECT key, radius, theta, v0, vn, seed, n_polygons, m_total, m_max, m_2nd,
                m_avg, n_fragments, damage_ratio, e0, specific_energy, plate_force_max,
                t_plate_force_max, e_kinetic_final / e0 AS e_kinetic_over_e0,
                (SELECT cj.round FROM campaign_jobs cj
                 WHERE cj.campaign = ?1 AND cj.key = campaign_points.key) AS round
         FROM campaign_points
         WHERE campaign = ?1 AND (?2 IS NULL OR key IN (SELECT value FROM json_each(?2)))
         ORDER BY radius, theta DESC, v0, seed",
    )?;
    let rows = stmt
        .query_map(params![name, scope], |r| {
            Ok(RunRow {
                key: r.get("key")?,
                radius: r.get("radius")?,
                theta: r.get("theta")?,
                v0: r.get("v0")?,
                vn: r.get("vn")?,
                seed: r.get("seed")?,
                n_polygons: r.get("n_polygons")?,
                m_total: r.get("m_total")?,
                m_max: r.get("m_max")?,
                m_2nd: r.get("m_2nd")?,
                m_avg: r.get("m_avg")?,
                n_fragments: r.get("n_fragments")?,
                damage_ratio: r.get("damage_ratio")?,
                e0: r.get("e0")?,
                specific_energy: r.get("specific_energy")?,
                plate_force_max: r.get("plate_force_max")?,
                t_plate_force_max: r.get("t_plate_force_max")?,
                e_kinetic_over_e0: r.get("e_kinetic_over_e0")?,
                round: r.get("round")?,
            })
        })?
        .collect::<rusqlite::Result<Vec<_>>>()?;
    Ok(rows)
}

fn load_fragments(
    conn: &Connection,
    name: &str,
    scope: Option<&str>,
    runs: &[RunRow],
) -> Result<Vec<RunFragments>> {
    let index: HashMap<&str, usize> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| (r.key.as_str(), i))
        .collect();
    let mut out = vec![RunFragments::default(); runs.len()];
    let mut stmt = conn.prepare(
        "SELECT f.key AS key, f.mass AS mass, f.vx AS vx, f.vy AS vy
         FROM campaign_jobs cj JOIN fragments f ON f.key = cj.key
         WHERE cj.campaign = ?1 AND (?2 IS NULL OR cj.key IN (SELECT value FROM json_each(?2)))
         ORDER BY f.key, f.idx",
    )?;
    let mut rows = stmt.query(params![name, scope])?;
    let mut last: Option<(String, usize)> = None;
    while let Some(r) = rows.next()? {
        let key = r.get_ref("key")?.as_str().map_err(rusqlite::Error::from)?;
        let slot = match &last {
            Some((k, i)) if k == key => Some(*i),
            _ => {
                let i = index.get(key).copied();
                last = i.map(|i| (key.to_string(), i));
                i
            }
        };
        if let Some(i) = slot {
            let f = &mut out[i];
            f.mass.push(r.get("mass")?);
            f.vx.push(r.get("vx")?);
            f.vy.push(r.get("vy")?);
        }
    }
    Ok(out)
}

/// One grouped query over the campaign's series: per run the sample count and time
/// span, the smallest kinetic energy and the earliest time it is reached, and the first
/// and last time with a positive plate force; for a run whose series a lean export
/// left out, the same summary as stored in `lean_runs`.
fn load_series_summaries(
    conn: &Connection,
    name: &str,
    scope: Option<&str>,
    runs: &[RunRow],
) -> Result<Vec<Option<SeriesSummary>>> {
    let index: HashMap<&str, usize> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| (r.key.as_str(), i))
        .collect();
    let mut out = vec![None; runs.len()];
    // The runs' series, keyed by job key, summarised as a lean export summarises them
    // (`SERIES_SUMMARY`), and the summaries that lean runs hold in their stead.
    let mut stmt = conn.prepare(&format!(
        "WITH s AS (SELECT s.key AS run, s.t, s.plate_force, s.e_kinetic
                    FROM campaign_jobs cj JOIN series s ON s.key = cj.key
                    WHERE cj.campaign = ?1
                      AND (?2 IS NULL OR cj.key IN (SELECT value FROM json_each(?2)))),
              {SERIES_SUMMARY}
         UNION ALL
         SELECT r.key, l.series_samples, l.t_first, l.t_last, l.e_kinetic_min,
                l.t_e_kinetic_min, l.t_contact_first, l.t_contact_last
         FROM campaign_jobs cj JOIN runs r ON r.key = cj.key
         JOIN lean_runs l ON l.run_id = r.run_id
         WHERE cj.campaign = ?1 AND l.series_samples > 0
           AND (?2 IS NULL OR cj.key IN (SELECT value FROM json_each(?2)))"
    ))?;
    let mut rows = stmt.query(params![name, scope])?;
    while let Some(r) = rows.next()? {
        let key = r.get_ref("run")?.as_str().map_err(rusqlite::Error::from)?;
        let Some(&i) = index.get(key) else { continue };
        let c0: Option<f64> = r.get("t_contact_first")?;
        let c1: Option<f64> = r.get("t_contact_last")?;
        out[i] = Some(SeriesSummary {
            samples: r.get::<_, i64>("series_samples")? as usize,
            t_first: r.get("t_first")?,
            t_last: r.get("t_last")?,
            e_kinetic_min: r.get("e_kinetic_min")?,
            t_e_kinetic_min: r.get("t_e_kinetic_min")?,
            contact: c0.zip(c1),
        });
    }
    Ok(out)
}

fn load_versions(conn: &Connection, name: &str, scope: Option<&str>) -> Result<Vec<VersionCount>> {
    let mut stmt = conn.prepare(
        "SELECT j.code_version AS code_version, j.model_version AS model_version, COUNT(*) AS runs
         FROM campaign_jobs cj JOIN jobs j ON j.key = cj.key
         JOIN runs r ON r.key = j.key
         WHERE cj.campaign = ?1 AND (?2 IS NULL OR cj.key IN (SELECT value FROM json_each(?2)))
         GROUP BY j.code_version, j.model_version
         ORDER BY j.model_version, j.code_version",
    )?;
    let rows = stmt
        .query_map(params![name, scope], |r| {
            Ok(VersionCount {
                code_version: r.get("code_version")?,
                model_version: r.get("model_version")?,
                runs: r.get::<_, i64>("runs")? as usize,
            })
        })?
        .collect::<rusqlite::Result<Vec<_>>>()?;
    Ok(rows)
}

/// The time series of one run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunSeries {
    /// Time (s).
    pub t: Vec<f64>,
    /// Plate force (dyn per cm of thickness).
    pub plate_force: Vec<f64>,
    /// Kinetic energy (erg).
    pub e_kinetic: Vec<f64>,
}

/// What the pictures of a chosen job need.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JobDetail {
    /// `jobs.params_json`.
    pub params_json: String,
    /// Time series.
    pub series: RunSeries,
    /// Broken beams, in the order they broke.
    pub breaks: Vec<Break>,
    /// The run came from a lean export, which left its series and broken beams out
    /// (it has a `lean_runs` row): `series` and `breaks` are empty, not the run's.
    pub lean: bool,
}

/// Loads parameters, time series and broken beams of the jobs `keys`, and whether a
/// lean export left the last two out (one query per table; the keys travel as one
/// JSON array).
pub fn load_details(conn: &Connection, keys: &[String]) -> Result<HashMap<String, JobDetail>> {
    let list = serde_json::Value::from(keys.to_vec()).to_string();
    let mut out: HashMap<String, JobDetail> = HashMap::new();
    {
        let mut stmt = conn.prepare(
            "SELECT key, params_json FROM jobs WHERE key IN (SELECT value FROM json_each(?1))",
        )?;
        let mut rows = stmt.query([&list])?;
        while let Some(r) = rows.next()? {
            out.entry(r.get("key")?).or_default().params_json = r.get("params_json")?;
        }
    }
    {
        let mut stmt = conn.prepare(
            "SELECT key, t, plate_force, e_kinetic FROM series
             WHERE key IN (SELECT value FROM json_each(?1)) ORDER BY key, idx",
        )?;
        let mut rows = stmt.query([&list])?;
        while let Some(r) = rows.next()? {
            let s = &mut out.entry(r.get("key")?).or_default().series;
            s.t.push(r.get("t")?);
            s.plate_force.push(r.get("plate_force")?);
            s.e_kinetic.push(r.get("e_kinetic")?);
        }
    }
    {
        let mut stmt = conn.prepare(
            "SELECT key, beam, i, j, t, step FROM breaks
             WHERE key IN (SELECT value FROM json_each(?1)) ORDER BY key, idx",
        )?;
        let mut rows = stmt.query([&list])?;
        while let Some(r) = rows.next()? {
            out.entry(r.get("key")?).or_default().breaks.push(Break {
                beam: r.get::<_, i64>("beam")? as u32,
                i: r.get::<_, i64>("i")? as u32,
                j: r.get::<_, i64>("j")? as u32,
                t: r.get("t")?,
                step: r.get::<_, i64>("step")? as u64,
            });
        }
    }
    {
        let mut stmt = conn.prepare(
            "SELECT r.key FROM lean_runs l JOIN runs r ON r.run_id = l.run_id
             WHERE r.key IN (SELECT value FROM json_each(?1))",
        )?;
        let mut rows = stmt.query([&list])?;
        while let Some(r) = rows.next()? {
            out.entry(r.get("key")?).or_default().lean = true;
        }
    }
    Ok(out)
}

/// The model keys campaign `name` sweeps (the `swept` list of its `model_json`;
/// empty for a campaign that sweeps none).
pub fn swept_keys(conn: &Connection, name: &str) -> Result<Vec<String>> {
    let json: Option<String> = conn
        .query_row(
            "SELECT model_json FROM campaigns WHERE name = ?1",
            [name],
            |r| r.get("model_json"),
        )
        .map(Some)
        .or_else(|e| match e {
            rusqlite::Error::QueryReturnedNoRows => Ok(None),
            e => Err(e),
        })?;
    let model: serde_json::Value = json
        .and_then(|j| serde_json::from_str(&j).ok())
        .unwrap_or_default();
    Ok(model["swept"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|k| k.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default())
}

/// The jobs of campaign `name` with their stored parameters (`jobs.params_json`), in
/// the campaign's order: (key, params_json).
pub fn read_job_params(conn: &Connection, name: &str) -> Result<Vec<(String, String)>> {
    let mut stmt = conn.prepare(
        "SELECT j.key AS key, j.params_json AS params_json
         FROM campaign_jobs cj JOIN jobs j ON j.key = cj.key
         WHERE cj.campaign = ?1 ORDER BY cj.position",
    )?;
    let rows = stmt
        .query_map([name], |r| Ok((r.get("key")?, r.get("params_json")?)))?
        .collect::<rusqlite::Result<Vec<_>>>()?;
    Ok(rows)
}

#[cfg(test)]
pub(crate) mod testdb {
    //! A synthetic in-memory store for the unit tests of the reads, the analysis and
    //! the report.

    use rusqlite::{params, Connection};

    /// One synthetic run.
    #[derive(Debug, Clone)]
    pub struct FakeRun {
        pub radius: f64,
        pub theta: f64,
        pub v0: f64,
        pub seed: i64,
        pub m_max: f64,
        pub m_2nd: f64,
        pub n_fragments: i64,
        pub damage: f64,
        pub plate_force: f64,
        /// Fragment masses (largest first) and velocities.
        pub fragments: Vec<(f64, f64, f64)>,
    }

    /// Sets the plate-force peak time of run `key` to `t_fmax` (s) and stores its time
    /// series `rows`: (t in s, plate force, kinetic energy).
    pub fn add_series(conn: &Connection, key: &str, t_fmax: f64, rows: &[(f64, f64, f64)]) {
        let n = conn
            .execute(
                "UPDATE runs SET t_plate_force_max = ?2 WHERE key = ?1",
                params![key, t_fmax],
            )
            .unwrap();
        assert_eq!(n, 1, "no run {key}");
        for (k, (t, f, ek)) in rows.iter().enumerate() {
            conn.execute(
                "INSERT INTO series VALUES (?1, ?2, ?3, ?4, ?5, 0)",
                params![key, k as i64, t, f, ek],
            )
            .unwrap();
        }
    }

    /// A fresh in-memory database with the schema.
    pub fn empty() -> Connection {
        let conn = Connection::open_in_memory().unwrap();
        for sql in crate::store::db::MIGRATIONS.iter() {
            conn.execute_batch(sql).unwrap();
        }
        conn
    }

    /// Inserts campaign `name` with `runs` (done) and `pending` (jobs without runs).
    pub fn insert(conn: &Connection, name: &str, runs: &[FakeRun], pending: &[FakeRun]) {
        conn.execute(
            "INSERT INTO campaigns VALUES (?1, 'synthetic', 'x.toml', '{}', '{}', 'now', 'now')",
            [name],
        )
        .unwrap();
        let m_total = 100.0;
        for (i, r) in runs.iter().chain(pending).enumerate() {
            let done = i < runs.len();
            let key = format!("{name}-{i}");
            let vn = r.v0 * r.theta.to_radians().sin();
            conn.execute(
                "INSERT INTO jobs (key, model_version, radius, v0, theta, seed, vn, params_json,
                                   status, code_version, created_at)
                 VALUES (?1, 1, ?2, ?3, ?4, ?5, ?6, '{}', ?7, 'test+abc', 'now')",
                params![
                    key,
                    r.radius,
                    r.v0,
                    r.theta,
                    r.seed,
                    vn,
                    if done { "done" } else { "pending" }
                ],
            )
            .unwrap();
            conn.execute(
                "INSERT INTO campaign_jobs (campaign, key, position) VALUES (?1, ?2, ?3)",
                params![name, key, i as i64],
            )
            .unwrap();
            if !done {
                continue;
            }
            let rest: Vec<f64> = r.fragments.iter().skip(1).map(|f| f.0).collect();
            let m1: f64 = rest.iter().sum();
            let m2: f64 = rest.iter().map(|m| m * m).sum();
            let e0 = 0.5 * m_total * r.v0 * r.v0;
            conn.execute(
                "INSERT INTO runs (key, model_version, n_polygons, n_beams, n_broken, damage_ratio,
                     n_fragments, m_total, m_max, m_2nd, moment_1, moment_2, m_avg, e0,
                     e_kinetic_final, e_broken, plate_force_max, t_plate_force_max, t_first_contact,
                     steps, dt, t_end, stop_reason, wall_seconds, polygon_steps_per_second)
                 VALUES (?1, 1, 100, 200, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10,
                                          ?11, ?12, 0, ?13, 0.001, 0, 1000, 1e-6, 0.01,
                                          'left_plate', 0.1, 1e6)",
                params![
                    key,
                    (r.damage * 200.0).round() as i64,
                    r.damage,
                    r.n_fragments,
                    m_total,
                    r.m_max,
                    r.m_2nd,
                    m1,
                    m2,
                    if m1 > 0.0 { m2 / m1 } else { 0.0 },
                    e0,
                    0.25 * e0,
                    r.plate_force,
                ],
            )
            .unwrap();
            for (k, f) in r.fragments.iter().enumerate() {
                conn.execute(
                    "INSERT INTO fragments VALUES (?1, ?2, ?3, 1, 0, 0, ?4, ?5)",
                    params![key, k as i64, f.0, f.1, f.2],
                )
                .unwrap();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::testdb::*;
    use super::*;
    use crate::analysis::seeds::point_stats;

    /// Every stored row of campaign `name`.
    fn load(conn: &Connection, name: &str, db: &str) -> CampaignRows {
        let info = read_info(conn, name, db).unwrap().unwrap();
        let grid = read_grid(conn, name, None).unwrap();
        read_campaign(conn, info, grid, None).unwrap()
    }

    fn run(v0: f64, seed: i64, m_max: f64, force: f64) -> FakeRun {
        FakeRun {
            radius: 3.0,
            theta: 90.0,
            v0,
            seed,
            m_max,
            m_2nd: 1.0,
            n_fragments: 3,
            damage: 0.1,
            plate_force: force,
            fragments: vec![(m_max, 0.0, 1.0), (1.0, 2.0, -3.0), (0.5, -1.0, 4.0)],
        }
    }

    #[test]
    fn means_and_standard_errors_are_aggregated_per_point() {
        let conn = empty();
        // v0 = 100: m_max 80, 90, 70 (mean 80, sd 10, se 10/sqrt 3); force 1e8 + 1, +2,
        // +3 (se 1/sqrt 3: no cancellation at 1e8); v0 = 200: a single run.
        let runs = vec![
            run(100.0, 1, 80.0, 1e8 + 1.0),
            run(100.0, 2, 90.0, 1e8 + 2.0),
            run(100.0, 3, 70.0, 1e8 + 3.0),
            run(200.0, 1, 50.0, 2e8),
        ];
        insert(&conn, "c", &runs, &[run(300.0, 1, 1.0, 1.0)]);
        let d = load(&conn, "c", "mem");
        assert_eq!(d.runs.len(), 4);
        let points = point_stats(&d.runs);
        assert_eq!(points.len(), 2);
        let p = &points[0];
        assert_eq!((p.v0, p.runs), (100.0, 3));
        assert!((p.m_max.mean - 0.8).abs() < 1e-12);
        let se = 0.1 / 3f64.sqrt();
        assert!((p.m_max.se.unwrap() - se).abs() < 1e-12, "{:?}", p.m_max);
        assert!((p.plate_force.se.unwrap() - 1.0 / 3f64.sqrt()).abs() < 1e-6);
        assert!((p.e_kinetic.mean - 0.25).abs() < 1e-12);
        assert!((p.m_avg.mean - (1.25 / 1.5) / 100.0).abs() < 1e-12);
        assert_eq!(points[1].m_max.se, None);
        // Fragments per run, largest first.
        assert_eq!(d.fragments[0].mass, vec![80.0, 1.0, 0.5]);
        assert_eq!(d.fragments[3].vy, vec![1.0, -3.0, 4.0]);
        // The pending point is missing.
        let missing: Vec<f64> = d
            .grid
            .iter()
            .filter(|g| g.done < g.jobs)
            .map(|g| g.v0)
            .collect();
        assert_eq!(missing, vec![300.0]);
        assert_eq!(d.versions.len(), 1);
        assert_eq!(d.versions[0].runs, 4);
        assert_eq!(d.versions[0].code_version.as_deref(), Some("test+abc"));
    }

    #[test]
    fn series_are_summarised_per_run() {
        let conn = empty();
        let runs = [run(100.0, 1, 80.0, 1.0), run(100.0, 2, 80.0, 1.0)];
        insert(&conn, "c", &runs, &[]);
        // E_k falls to 2 at 2 ms (and again at 3 ms: the first counts); the plate
        // pushes from 1 ms to 2 ms.
        add_series(
            &conn,
            "c-0",
            1.5e-3,
            &[
                (0.0, 0.0, 10.0),
                (1e-3, 5.0, 4.0),
                (2e-3, 7.0, 2.0),
                (3e-3, 0.0, 2.0),
                (4e-3, 0.0, 3.0),
            ],
        );
        let d = load(&conn, "c", "mem");
        assert_eq!(d.runs[0].t_plate_force_max, 1.5e-3);
        assert_eq!(d.runs[1].plate_force_max, 1.0);
        let s = d.series[0].unwrap();
        assert_eq!(s.samples, 5);
        assert_eq!((s.t_first, s.t_last), (0.0, 4e-3));
        assert_eq!((s.e_kinetic_min, s.t_e_kinetic_min), (2.0, 2e-3));
        assert_eq!(s.contact, Some((1e-3, 2e-3)));
        assert_eq!(s.sample_interval(), Some(1e-3));
        // The second run has no series.
        assert_eq!(d.series[1], None);
    }

    #[test]
    fn details_are_loaded_for_the_chosen_keys_only() {
        let conn = empty();
        insert(&conn, "c", &[run(100.0, 1, 80.0, 1.0)], &[]);
        conn.execute(
            "INSERT INTO series VALUES ('c-0', 0, 0.0, 5.0, 7.0, 0), ('c-0', 1, 1e-3, 6.0, 3.0, 1)",
            [],
        )
        .unwrap();
        conn.execute(
            "INSERT INTO breaks VALUES ('c-0', 0, 4, 1, 2, 2e-4, 20)",
            [],
        )
        .unwrap();
        let d = load_details(&conn, &["c-0".to_string()]).unwrap();
        let j = &d["c-0"];
        assert_eq!(j.params_json, "{}");
        assert_eq!(j.series.t, vec![0.0, 1e-3]);
        assert_eq!(j.series.e_kinetic, vec![7.0, 3.0]);
        assert_eq!(j.breaks.len(), 1);
        assert_eq!((j.breaks[0].beam, j.breaks[0].step), (4, 20));
        assert!(load_details(&conn, &["other".to_string()])
            .unwrap()
            .is_empty());
    }
}
