//! The refined velocities of campaigns (`refinements`, schema 5): what `shatter
//! refine` added, read back by every command that expands a campaign's spec, and the
//! campaign's stored spec, from which `refine` expands it.

use rusqlite::{params, OptionalExtension};
use serde_json::{Map, Value};

use super::db::{Store, StoreError};
use super::jobs::NOW;
use crate::campaign::{Axis, Refinement, Spec};

/// A campaign as registered: its spec file (as given) and its checked spec.
#[derive(Debug, Clone)]
pub struct StoredSpec {
    /// The spec file it was last registered from.
    pub file: String,
    /// The spec, as stored in `campaigns.spec_json`.
    pub spec: Spec,
    /// `campaigns.model_json`.
    pub model_json: String,
}

impl Store {
    /// The refined velocities of campaign `name`, in the order (round, radius, theta,
    /// model point, velocity); with the axis each was stored for.
    pub fn refinements(&self, name: &str) -> Result<Vec<(Axis, Refinement)>, StoreError> {
        let mut stmt = self.conn.prepare(
            "SELECT radius, theta, model_point, velocity, axis, round, criterion
             FROM refinements WHERE campaign = ?1
             ORDER BY round, radius, theta, model_point, velocity",
        )?;
        let rows = stmt.query_map([name], |r| {
            Ok((
                r.get::<_, f64>(0)?,
                r.get::<_, f64>(1)?,
                r.get::<_, String>(2)?,
                r.get::<_, f64>(3)?,
                r.get::<_, String>(4)?,
                r.get::<_, i64>(5)?,
                r.get::<_, String>(6)?,
            ))
        })?;
        let mut out = Vec::new();
        for row in rows {
            let (radius, theta, point, velocity, axis, round, criterion) = row?;
            let model_point = match serde_json::from_str::<Value>(&point) {
                Ok(Value::Object(m)) => m,
                _ => Map::new(),
            };
            let Some(axis) = Axis::parse(&axis) else {
                continue;
            };
            out.push((
                axis,
                Refinement {
                    radius,
                    theta,
                    model_point,
                    velocity,
                    round: u32::try_from(round).unwrap_or(0),
                    criterion,
                },
            ));
        }
        Ok(out)
    }

    /// The refined velocities of campaign `name` that were stored for `axis` (those
    /// of another axis are of an earlier form of the spec, and left out).
    pub fn refinements_on(&self, name: &str, axis: Axis) -> Result<Vec<Refinement>, StoreError> {
        Ok(self
            .refinements(name)?
            .into_iter()
            .filter(|(a, _)| *a == axis)
            .map(|(_, r)| r)
            .collect())
    }

    /// Stores the refined velocities `refs` of campaign `name` (on `axis`), in one
    /// transaction; those it has already (same group and velocity) are left as they
    /// are. Returns how many were new.
    pub fn add_refinements(
        &mut self,
        name: &str,
        axis: Axis,
        refs: &[Refinement],
    ) -> Result<usize, StoreError> {
        let tx = self.conn.transaction()?;
        let mut n = 0;
        {
            let mut stmt = tx.prepare(&format!(
                "INSERT OR IGNORE INTO refinements
                     (campaign, radius, theta, model_point, velocity, axis, round, criterion,
                      created_at)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, {NOW})"
            ))?;
            for r in refs {
                n += stmt.execute(params![
                    name,
                    r.radius,
                    r.theta,
                    r.model_point_json(),
                    r.velocity,
                    axis.as_str(),
                    r.round,
                    r.criterion,
                ])?;
            }
        }
        tx.commit()?;
        Ok(n)
    }

    /// The spec campaign `name` was last registered with, or `None` if the store has
    /// no such campaign. An error if the stored spec cannot be read back.
    pub fn stored_spec(&self, name: &str) -> Result<Option<StoredSpec>, StoreError> {
        let row: Option<(String, String, String)> = self
            .conn
            .query_row(
                "SELECT spec_file, spec_json, model_json FROM campaigns WHERE name = ?1",
                [name],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )
            .optional()?;
        let Some((file, json, model_json)) = row else {
            return Ok(None);
        };
        let spec: Spec = serde_json::from_str(&json).map_err(|e| StoreError::StoredSpec {
            name: name.to_string(),
            path: self.path_str(),
            reason: e.to_string(),
        })?;
        Ok(Some(StoredSpec {
            file,
            spec,
            model_json,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::Campaign;
    use std::path::Path;

    const SPEC: &str = "name = \"t\"\n[sweep]\nradius = [4]\nv0 = [100, 300]\ntheta = [90]\nseeds = 2\nweibull_k = [0, 5]\n";

    fn refinement(v: f64, k: f64, round: u32) -> Refinement {
        let mut m = Map::new();
        m.insert("weibull_k".into(), Value::from(k));
        Refinement {
            radius: 4.0,
            theta: 90.0,
            model_point: m,
            velocity: v,
            round,
            criterion: "m2nd_peak".into(),
        }
    }

    #[test]
    fn refinements_round_trip_and_expand_with_every_seed() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = Store::open(&dir.path().join("s.sqlite")).unwrap();
        let spec = Spec::parse(SPEC, Path::new("t.toml")).unwrap();
        let c = Campaign::new("t.toml".into(), spec).unwrap();
        s.register(&c).unwrap();
        let refs = [refinement(200.0, 5.0, 1), refinement(150.0, 0.0, 2)];
        assert_eq!(s.add_refinements("t", Axis::V0, &refs).unwrap(), 2);
        assert_eq!(
            s.add_refinements("t", Axis::V0, &refs).unwrap(),
            0,
            "idempotent"
        );
        let back = s.refinements_on("t", Axis::V0).unwrap();
        assert_eq!(back, refs, "read back in round order");
        assert!(s.refinements_on("t", Axis::Vn).unwrap().is_empty());
        let stored = s.stored_spec("t").unwrap().unwrap();
        assert_eq!(stored.spec, c.spec, "the spec reads back from spec_json");
        assert_eq!(stored.model_json, c.model_json);
        let refined = Campaign::new(stored.file, stored.spec)
            .unwrap()
            .with_refinements(&back)
            .unwrap();
        assert_eq!(refined.jobs.len(), c.jobs.len() + 4);
        assert_eq!(refined.spec_jobs(), c.jobs.len());
        assert_eq!(
            refined.jobs[..c.jobs.len()],
            c.jobs[..],
            "the spec's jobs first"
        );
        let added: Vec<(f64, f64, u64, u32)> = refined.jobs[c.jobs.len()..]
            .iter()
            .map(|j| {
                (
                    j.params.v0,
                    j.params.strength.weibull_k,
                    j.params.seed,
                    j.round,
                )
            })
            .collect();
        assert_eq!(
            added,
            [
                (200.0, 5.0, 1, 1),
                (200.0, 5.0, 2, 1),
                (150.0, 0.0, 1, 2),
                (150.0, 0.0, 2, 2)
            ]
        );
        // Registered, the refined jobs stay linked, with their round; a second
        // registration of the same campaign changes nothing.
        s.register(&refined).unwrap();
        assert!(s.begin_registration(&refined).unwrap());
        let rounds: Vec<i64> = s
            .conn
            .prepare("SELECT round FROM campaign_jobs ORDER BY position")
            .unwrap()
            .query_map([], |r| r.get(0))
            .unwrap()
            .map(Result::unwrap)
            .collect();
        assert_eq!(rounds, [0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 2, 2]);
        // A refinement of a model point the spec no longer has adds nothing.
        let gone = c
            .clone()
            .with_refinements(&[refinement(120.0, 9.0, 1)])
            .unwrap();
        assert_eq!(gone.jobs.len(), c.jobs.len());
        assert!(gone.refinements.is_empty());
    }
}
