//! The state of one run and its time step: prediction, geometry update, beam, contact
//! and plate forces, breaking, correction; and [`simulate`], which runs an impact from
//! the initial state to the stop rule and collects the observables.
//!
//! The step loop allocates nothing (buffers are reused) and costs O(N): beams are a
//! fixed list, contacts come from a Verlet list rebuilt in O(N) from a cell grid.
//!
//! With more than one thread ([`World::with_threads`]) the loops over polygons, beams
//! and pairs run in chunks on the run's own team of threads ([`super::chunks`],
//! [`super::team`]). Every
//! chunk computes its items' forces into per-item records and per-chunk lists; the
//! loads of a polygon are then summed in the order of the serial loop (its beams in
//! beam order, then its contacts in pair order, then the plate), so the results are
//! bit for bit the same on any number of threads.

use std::time::Instant;

use super::beam::{beam_energy, beam_load, break_measure, may_break, BeamStiffness};
use super::chunks::{for_chunks, for_chunks_beside, Verts, MAX_CHUNKS};
use super::clip::{facing_edge, ClipOutput};
use super::contact::{plate_contact, polygon_contact, Body, ContactLaw, PairConsts};
use super::disc::Disc;
use super::fragments::{fragment_table, label_fragments};
use super::integrator::{correct, predict, Dof};
use super::neighbors::{NeighborList, Pair, NO_BEAM, NO_EDGE};
use super::observe::{Break, RunOptions, RunResult, Sample, Snapshot, StopReason};
use super::rigid::RigidMotion;
use super::strength::{beam_thresholds, Threshold};
use super::team::Team;
use super::{Integrator, Params, SimError, Vec2, MODEL_VERSION};

/// Energies of the current state, erg.
#[derive(Debug, Clone, Copy, Default)]
pub struct Energies {
    /// Kinetic energy, translation and rotation.
    pub kinetic: f64,
    /// Elastic energy of the intact beams.
    pub beams: f64,
    /// Elastic energy of the polygon-polygon overlaps (estimate).
    pub contacts: f64,
    /// Elastic energy of the plate overlaps (estimate).
    pub plate: f64,
    /// Energy lost with broken beams so far.
    pub broken: f64,
    /// Energy taken by the internal damping so far (`internal_damping`).
    pub damped: f64,
}

/// What the force loops read of one polygon, in one record: its current (predicted)
/// kinematics and the static data of a [`Body`].
#[derive(Debug, Clone, Copy)]
struct Rec {
    /// Centre of mass, cm.
    x: Vec2,
    /// Velocity, cm/s.
    v: Vec2,
    /// Angular velocity, rad/s.
    omega: f64,
    /// (cos, sin) of the rotation since the start.
    rot: (f64, f64),
    /// Mass, g.
    mass: f64,
    /// Radius of the circle of equal area, cm.
    r_eq: f64,
    /// Bounding radius, cm.
    r_bound: f64,
    /// Rotation since the start, rad, of the predicted state (the one `rot` and the
    /// world vertices are of).
    psi: f64,
    /// The range of its vertices in the vertex arrays.
    verts: (u32, u32),
}

/// The loads accumulated on one polygon in a step.
#[derive(Debug, Clone, Copy)]
struct Load {
    /// Force, dyn.
    f: Vec2,
    /// Torque, dyn cm.
    t: f64,
}

impl Load {
    const ZERO: Load = Load {
        f: Vec2::new(0.0, 0.0),
        t: 0.0,
    };
}

/// What the beam loop leaves of one intact beam for the sum of the loads.
#[derive(Debug, Clone, Copy, Default)]
struct BeamOut {
    /// Force on i, dyn (the force on j is its opposite).
    f: Vec2,
    /// Torque on i, dyn cm.
    t_i: f64,
    /// Torque on j, dyn cm.
    t_j: f64,
}

/// One contact found by the pair loop: the force on j and the torque arms' crosses.
#[derive(Debug, Clone, Copy)]
struct Hit {
    /// First polygon.
    i: u32,
    /// Second polygon.
    j: u32,
    /// Force on j, dyn (on i its opposite).
    f: Vec2,
    /// Torque of the force on i, with the sign of the force on j, dyn cm.
    t_i: f64,
    /// Torque of the force on j, dyn cm.
    t_j: f64,
}

/// What one chunk of a loop leaves for the serial fold, in item order; reused from
/// step to step (cleared, never shrunk). Aligned to two cache lines, so that chunks on
/// different threads never write to one line (the lengths of the vectors change with
/// every push).
#[derive(Debug, Default)]
#[repr(align(128))]
struct Scratch {
    /// Beams that break in this step: (beam, elastic energy lost, erg).
    breaks: Vec<(u32, f64)>,
    /// Contacts of this step.
    hits: Vec<Hit>,
    /// Plate forces of the polygons touching the plate, dyn.
    plate: Vec<f64>,
    /// Power taken by the internal damping from each damped polygon, erg/s.
    damped: Vec<f64>,
    /// Clipping buffers.
    clip: Box<(ClipOutput, ClipOutput)>,
}

/// What [`beam_item`] found of one intact beam.
enum BeamItem {
    /// It holds and loads its polygons.
    Holds(BeamOut),
    /// It reaches the breaking criterion and breaks, losing this elastic energy, erg.
    Breaks(f64),
}

/// The load of beam `b` (stiffness `stiff`, thresholds `th`) between the polygons of
/// records `ri` and `rj`, or its breaking; `p` the run's parameters.
#[inline(always)]
fn beam_item(
    p: &Params,
    b: &super::Beam,
    stiff: &BeamStiffness,
    th: &Threshold,
    ri: &Rec,
    rj: &Rec,
) -> BeamItem {
    let load = beam_load(b, stiff, rj.x - ri.x, ri.rot, rj.rot);
    if p.strength.breaking
        && may_break(&load, 0.5 * th.eps, 0.5 * th.theta)
        && break_measure(&load, th.eps, th.theta, p.strength.tension_only) >= 1.0
    {
        return BeamItem::Breaks(beam_energy(b, &load, p.beam_modulus));
    }
    let mut f = load.force_i;
    let gamma = p.beam_damping;
    if gamma > 0.0 {
        let m_eff = ri.mass * rj.mass / (ri.mass + rj.mass);
        let rel = (rj.v - ri.v).dot(&load.e_t);
        f += load.e_t * (gamma * m_eff * rel);
    }
    BeamItem::Holds(BeamOut {
        f,
        t_i: load.torque_i,
        t_j: load.torque_j,
    })
}

/// The contact of one candidate pair, if any, with the records `rec`, world vertices
/// `verts` and broken flags `broken` of the step; updates the pair's history.
#[inline(always)]
fn pair_item(
    law: &ContactLaw,
    pair: &mut Pair,
    rec: &[Rec],
    verts: &[Vec2],
    broken: &[bool],
    clip: &mut (ClipOutput, ClipOutput),
) -> Option<Hit> {
    let cross = |a: Vec2, b: Vec2| a.x * b.y - a.y * b.x;
    let (i, j) = (pair.i as usize, pair.j as usize);
    let (ri, rj) = (&rec[i], &rec[j]);
    let reach = ri.r_bound + rj.r_bound;
    let mut state = pair.state;
    let d = rj.x - ri.x;
    if d.norm_squared() >= reach * reach {
        if state.spring != 0.0 {
            pair.state.spring = 0.0;
        }
        return None;
    }
    if state.still_separated(d, ri.psi, rj.psi, ri.r_bound, rj.r_bound) {
        return None;
    }
    let bonded = pair.beam != NO_BEAM && !broken[pair.beam as usize];
    let (a, b) = (body(ri, verts), body(rj, verts));
    if state.edge == NO_EDGE {
        state.edge = facing_edge(b.verts, a.x);
    }
    let hit = polygon_contact(law, &a, &b, &pair.consts, &mut state, !bonded, clip);
    pair.state = state;
    hit.map(|c| {
        let f = c.force_j;
        Hit {
            i: pair.i,
            j: pair.j,
            f,
            t_i: cross(c.point - ri.x, f),
            t_j: cross(c.point - rj.x, f),
        }
    })
}

/// Chunks per thread of a run on more than one thread: more chunks than threads even
/// out the contact loop, whose cost is uneven across the disc (a thread done with its
/// own block takes the chunks still waiting in the others').
const CHUNKS_PER_THREAD: usize = 4;

/// The most threads one run may be split over.
pub const MAX_THREADS: usize = MAX_CHUNKS;

/// The [`Body`] of the polygon with record `r`, its vertices taken from `verts`.
#[inline(always)]
fn body<'a>(r: &Rec, verts: &'a [Vec2]) -> Body<'a> {
    Body {
        verts: &verts[r.verts.0 as usize..r.verts.1 as usize],
        x: r.x,
        v: r.v,
        omega: r.omega,
        mass: r.mass,
        r_eq: r.r_eq,
        r_bound: r.r_bound,
        psi: r.psi,
    }
}

/// One run in progress.
#[derive(Debug)]
pub struct World {
    /// The parameters of the run.
    pub params: Params,
    /// The initial geometry.
    pub disc: Disc,
    /// Time step, s.
    pub dt: f64,
    /// Simulated time, s.
    pub t: f64,
    /// Steps done.
    pub step: u64,
    // Per polygon, static.
    mass: Vec<f64>,
    inertia: Vec<f64>,
    r_eq: Vec<f64>,
    r_bound: Vec<f64>,
    local: Vec<Vec2>,
    // Per polygon, dynamic: scaled derivatives of x, y, psi.
    g: Vec<[Dof; 3]>,
    // Kinematics of the current state: the velocities live in `rec` only; `pos`
    // (for the neighbour list) and `psi` (for snapshots) are kept contiguous.
    pos: Vec<Vec2>,
    psi: Vec<f64>,
    rec: Vec<Rec>,
    verts: Vec<Vec2>,
    // Where each polygon's vertices start in `verts` and `local` (n + 1 entries).
    vstart: Vec<u32>,
    // The loads of the step.
    load: Vec<Load>,
    // Beams.
    // Per beam its stiffness and its breaking thresholds, in one record: the beam
    // loop reads them together.
    stiffness: Vec<(BeamStiffness, Threshold)>,
    broken: Vec<bool>,
    adj_start: Vec<u32>,
    adj: Vec<(u32, u32)>,
    // Per polygon its beams in increasing order (CSR over `inc_start`), each as
    // `beam << 1 | end` with end 0 when the polygon is the beam's i, 1 when its j.
    inc_start: Vec<u32>,
    inc: Vec<u32>,
    // Per beam, what the beam loop of the step left for the loads.
    beam_out: Vec<BeamOut>,
    // Contacts.
    neighbors: NeighborList,
    law: ContactLaw,
    // Threads: the run's own team (None: this thread alone), and one scratch record
    // per chunk.
    team: Option<Team>,
    scratch: Vec<Scratch>,
    /// Beams broken so far, in order.
    pub breaks: Vec<Break>,
    /// Elastic energy lost with broken beams, erg.
    pub e_broken: f64,
    /// Total plate force of the last step, dyn.
    pub plate_force: f64,
    /// Whether any polygon touched the plate in the last step.
    pub touching: bool,
    /// The fragments' rigid motions, for the internal damping (None when it is off).
    rigid: Option<RigidMotion>,
    /// How many beams had broken when the fragments were last labelled.
    rigid_breaks: usize,
    /// Energy taken by the internal damping so far, erg.
    pub e_damped: f64,
}

/// The time-step bound of a disc: `dt_factor / omega_max`, with `omega_max` the
/// largest of the per-polygon frequencies `sqrt(k / m)` (k: the sum of the axial,
/// shear and contact stiffnesses of its beams and neighbours, plus the plate
/// stiffness `E_p 2 r_bound / r_eq`) and `sqrt(k_rot / J)` (k_rot: the bending
/// stiffnesses `4 E_b I / l0` of its beams). Gear's corrector is stable up to
/// omega dt ~ 0.45; the default factor 0.3 stays inside.
pub fn stable_dt(disc: &Disc, p: &Params) -> f64 {
    let n = disc.polygons.len();
    let mut k = vec![0.0; n];
    let mut kr = vec![0.0; n];
    for b in &disc.beams {
        let (ri, rj) = (
            disc.polygons[b.i as usize].r_eq,
            disc.polygons[b.j as usize].r_eq,
        );
        let l_c = 2.0 / (1.0 / ri + 1.0 / rj);
        let kb = p.beam_modulus * b.width / b.l0
            + 12.0 * p.beam_modulus * b.inertia / b.l0.powi(3)
            + p.young_modulus * b.width / l_c;
        let kbr = 4.0 * p.beam_modulus * b.inertia / b.l0;
        for idx in [b.i as usize, b.j as usize] {
            k[idx] += kb;
            kr[idx] += kbr;
        }
    }
    let mut omega_max: f64 = 0.0;
    for (i, poly) in disc.polygons.iter().enumerate() {
        let kp = p.plate_modulus * 2.0 * poly.r_bound / poly.r_eq;
        omega_max = omega_max
            .max(((k[i] + kp) / poly.mass).sqrt())
            .max((kr[i] / poly.inertia).sqrt());
    }
    p.dt_factor / omega_max
}

impl World {
    /// Builds the initial state: the disc at rest relative to itself, its lowest point a
    /// hair above the plate, every polygon moving with `v0 (cos theta, -sin theta)`.
    pub fn new(params: &Params) -> Result<World, SimError> {
        params.validate()?;
        let disc = Disc::build(params)?;
        let bound = stable_dt(&disc, params);
        let dt = if params.dt > 0.0 {
            if params.dt > bound && !params.force {
                return Err(SimError::TimeStepTooLarge {
                    dt: params.dt,
                    bound,
                });
            }
            params.dt
        } else {
            bound
        };
        let n = disc.polygons.len();
        let th = params.theta.to_radians();
        let v0 = Vec2::new(params.v0 * th.cos(), -params.v0 * th.sin());
        let mut vstart = Vec::with_capacity(n + 1);
        let mut local = Vec::new();
        vstart.push(0);
        for p in &disc.polygons {
            local.extend_from_slice(&p.local);
            vstart.push(local.len() as u32);
        }
        let g = disc
            .polygons
            .iter()
            .map(|p| {
                [
                    [p.center.x, v0.x * dt, 0.0, 0.0, 0.0, 0.0],
                    [p.center.y, v0.y * dt, 0.0, 0.0, 0.0, 0.0],
                    [0.0; 6],
                ]
            })
            .collect();
        let rec = disc
            .polygons
            .iter()
            .zip(vstart.windows(2))
            .map(|(p, w)| Rec {
                x: Vec2::zeros(),
                v: Vec2::zeros(),
                omega: 0.0,
                rot: (1.0, 0.0),
                mass: p.mass,
                r_eq: p.r_eq,
                r_bound: p.r_bound,
                psi: 0.0,
                verts: (w[0], w[1]),
            })
            .collect();
        // Adjacency (CSR): for each polygon its (neighbour, beam) sorted by neighbour.
        let mut deg = vec![0u32; n + 1];
        for b in &disc.beams {
            deg[b.i as usize] += 1;
            deg[b.j as usize] += 1;
        }
        let mut adj_start = vec![0u32; n + 1];
        for i in 0..n {
            adj_start[i + 1] = adj_start[i] + deg[i];
        }
        let mut fill = adj_start.clone();
        let mut adj = vec![(0u32, 0u32); 2 * disc.beams.len()];
        for (k, b) in disc.beams.iter().enumerate() {
            adj[fill[b.i as usize] as usize] = (b.j, k as u32);
            fill[b.i as usize] += 1;
            adj[fill[b.j as usize] as usize] = (b.i, k as u32);
            fill[b.j as usize] += 1;
        }
        for i in 0..n {
            adj[adj_start[i] as usize..adj_start[i + 1] as usize].sort_unstable();
        }
        // The same, by beam (`adj` is filled in beam order, so each polygon's beams
        // come out sorted).
        let mut inc = vec![0u32; 2 * disc.beams.len()];
        let mut fill = adj_start.clone();
        for (k, b) in disc.beams.iter().enumerate() {
            for (p, end) in [(b.i, 0), (b.j, 1)] {
                inc[fill[p as usize] as usize] = (k as u32) << 1 | end;
                fill[p as usize] += 1;
            }
        }
        let law = ContactLaw {
            modulus: params.young_modulus,
            damping: params.contact_damping,
            friction: params.friction,
            k_t: params.tangential_ratio * params.young_modulus,
            dt,
            with_energy: false,
        };
        let mut w = World {
            params: params.clone(),
            dt,
            t: 0.0,
            step: 0,
            mass: disc.polygons.iter().map(|p| p.mass).collect(),
            inertia: disc.polygons.iter().map(|p| p.inertia).collect(),
            r_eq: disc.polygons.iter().map(|p| p.r_eq).collect(),
            r_bound: disc.polygons.iter().map(|p| p.r_bound).collect(),
            verts: vec![Vec2::zeros(); local.len()],
            local,
            vstart,
            g,
            pos: vec![Vec2::zeros(); n],
            psi: vec![0.0; n],
            rec,
            load: vec![
                Load {
                    f: Vec2::zeros(),
                    t: 0.0
                };
                n
            ],
            stiffness: disc
                .beams
                .iter()
                .map(|b| BeamStiffness::new(b, params.beam_modulus))
                .zip(beam_thresholds(disc.beams.len(), params))
                .collect(),
            broken: vec![false; disc.beams.len()],
            inc_start: adj_start.clone(),
            inc,
            adj_start,
            adj,
            beam_out: vec![BeamOut::default(); disc.beams.len()],
            neighbors: NeighborList::new(0.1 * params.lattice.polygon_size),
            law,
            team: None,
            scratch: vec![Scratch::default()],
            breaks: Vec::new(),
            e_broken: 0.0,
            plate_force: 0.0,
            touching: false,
            rigid: None,
            rigid_breaks: 0,
            e_damped: 0.0,
            disc,
        };
        if params.internal_damping > 0.0 {
            w.rigid = Some(RigidMotion::new(n, &w.disc.beams, &w.broken));
        }
        w.update_kinematics();
        Ok(w)
    }

    /// [`World::new`], its step's loops split over `threads` threads (a team of its
    /// own, at most [`MAX_THREADS`]; 0 or 1: this thread alone). The results do not
    /// depend on `threads`.
    pub fn with_threads(params: &Params, threads: usize) -> Result<World, SimError> {
        if threads > MAX_THREADS {
            return Err(SimError::Threads(format!(
                "{threads} threads asked for, at most {MAX_THREADS}"
            )));
        }
        let mut w = World::new(params)?;
        if threads > 1 {
            let team =
                Team::new(threads, "shatter-sim").map_err(|e| SimError::Threads(e.to_string()))?;
            w.team = Some(team);
            let chunks = (threads * CHUNKS_PER_THREAD).min(MAX_CHUNKS);
            w.scratch = (0..chunks).map(|_| Scratch::default()).collect();
        }
        Ok(w)
    }

    /// The number of threads the step's loops run on.
    pub fn threads(&self) -> usize {
        self.team.as_ref().map_or(1, Team::threads)
    }

    /// Number of polygons.
    pub fn len(&self) -> usize {
        self.mass.len()
    }

    /// Whether the disc is empty (never, for a built disc).
    pub fn is_empty(&self) -> bool {
        self.mass.is_empty()
    }

    /// Gives every polygon an extra velocity, cm/s, and angular velocity, rad/s (for
    /// tests of free vibration).
    pub fn perturb(&mut self, dv: &[Vec2], domega: &[f64]) {
        for i in 0..self.len() {
            self.g[i][0][1] += dv[i].x * self.dt;
            self.g[i][1][1] += dv[i].y * self.dt;
            self.g[i][2][1] += domega[i] * self.dt;
        }
        self.update_kinematics();
    }

    /// Moves the whole disc by `d`, cm (for tests away from the plate).
    pub fn shift(&mut self, d: Vec2) {
        for i in 0..self.len() {
            self.g[i][0][0] += d.x;
            self.g[i][1][0] += d.y;
        }
        self.update_kinematics();
    }

    /// The kinematics of one polygon from its degrees of freedom `x`, `y`, `p`: the
    /// record `r`, position `pos`, rotation `psi` and its world vertices `verts` (of
    /// its vertices `local` in the body frame).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn kinematics(
        x: &Dof,
        y: &Dof,
        p: &Dof,
        inv_dt: f64,
        r: &mut Rec,
        pos: &mut Vec2,
        psi: &mut f64,
        verts: &mut [Vec2],
        local: &[Vec2],
    ) {
        let c = Vec2::new(x[0], y[0]);
        let v = Vec2::new(x[1] * inv_dt, y[1] * inv_dt);
        let w = p[1] * inv_dt;
        *pos = c;
        *psi = p[0];
        let (s, co) = p[0].sin_cos();
        (r.x, r.v, r.omega, r.rot, r.psi) = (c, v, w, (co, s), p[0]);
        for (vert, l) in verts.iter_mut().zip(local) {
            *vert = c + Vec2::new(co * l.x - s * l.y, s * l.x + co * l.y);
        }
    }

    /// Copies positions, velocities, rotations and world vertices out of the
    /// integrator state.
    fn update_kinematics(&mut self) {
        let inv_dt = 1.0 / self.dt;
        let out = self.pos.iter_mut().zip(&mut self.psi);
        for (([x, y, p], r), (pos, psi)) in self.g.iter().zip(&mut self.rec).zip(out) {
            let (a, b) = (r.verts.0 as usize, r.verts.1 as usize);
            let (verts, local) = (&mut self.verts[a..b], &self.local[a..b]);
            Self::kinematics(x, y, p, inv_dt, r, pos, psi, verts, local);
        }
    }

    fn beam_between(adj_start: &[u32], adj: &[(u32, u32)], i: u32, j: u32) -> u32 {
        let s = &adj[adj_start[i as usize] as usize..adj_start[i as usize + 1] as usize];
        s.iter()
            .find(|&&(n, _)| n == j)
            .map(|&(_, b)| b)
            .unwrap_or(NO_BEAM)
    }

    /// Advances one time step.
    pub fn step(&mut self) {
        let team = self.team.take();
        self.step_on(team.as_ref());
        self.team = team;
    }

    /// One time step, its loops on `team` (or on this thread).
    fn step_on(&mut self, team: Option<&Team>) {
        let scheme = self.params.integrator;
        self.predict_kinematics(team, scheme);
        if self.neighbors.needs_rebuild(&self.pos) {
            let (s, a) = (&self.adj_start, &self.adj);
            let (r_eq, mass) = (&self.r_eq, &self.mass);
            self.neighbors.rebuild(&self.pos, &self.r_bound, |i, j| {
                let (iu, ju) = (i as usize, j as usize);
                (
                    Self::beam_between(s, a, i, j),
                    PairConsts::new(r_eq[iu], mass[iu], r_eq[ju], mass[ju]),
                )
            });
        }
        self.beam_forces(team);
        self.contact_forces(team);
        self.plate_and_correct(team, scheme);
        self.step += 1;
        self.t = self.step as f64 * self.dt;
    }

    /// Predicts every degree of freedom one step ahead and copies the predicted
    /// kinematics out, as [`World::update_kinematics`] does, in the same pass.
    fn predict_kinematics(&mut self, team: Option<&Team>, scheme: Integrator) {
        let inv_dt = 1.0 / self.dt;
        let local = &self.local;
        let verts = Verts {
            verts: &mut self.verts,
            start: &self.vstart,
        };
        let parts = (
            (&mut self.g[..], &mut self.rec[..]),
            &mut self.pos[..],
            &mut self.psi[..],
            verts,
        );
        let n = self.mass.len();
        for_chunks(
            team,
            n,
            parts,
            &mut self.scratch,
            &|_, ((g, rec), pos, psi, mut verts), _| {
                let out = pos.iter_mut().zip(psi.iter_mut());
                for (([x, y, p], r), (pos, psi)) in g.iter_mut().zip(rec.iter_mut()).zip(out) {
                    predict(scheme, x);
                    predict(scheme, y);
                    predict(scheme, p);
                    let (a, b) = (r.verts.0 as usize, r.verts.1 as usize);
                    let vs = verts.of(r.verts);
                    Self::kinematics(x, y, p, inv_dt, r, pos, psi, vs, &local[a..b]);
                }
            },
        );
    }

    /// The beams' loads: the intact beams load their polygons, those that reach the
    /// breaking criterion break (in beam order: `breaks`, `e_broken`). On one thread,
    /// the loads go straight to the polygons (which start from zero); on a team, each
    /// beam's goes into `beam_out` and [`World::beam_loads`] sums them per polygon in
    /// the same order.
    fn beam_forces(&mut self, team: Option<&Team>) {
        let t = self.step as f64 * self.dt;
        // The fragments' rigid motions of the predicted state, for the internal
        // damping: on a team, beside the beam loop (it reads the broken flags as they
        // were before this step's breaks, as the loop does).
        let n_breaks = self.breaks.len();
        let (beams, broken, rec) = (&self.disc.beams, &self.broken, &self.rec);
        let (mass, inertia) = (&self.mass, &self.inertia);
        let (rigid, rigid_breaks) = (&mut self.rigid, &mut self.rigid_breaks);
        let mut measure = move || {
            if let Some(rigid) = rigid {
                if n_breaks != *rigid_breaks {
                    rigid.relabel(beams, broken);
                    *rigid_breaks = n_breaks;
                }
                let states = rec.iter().map(|r| (r.x, r.v, r.omega));
                rigid.measure(mass, inertia, states);
            }
        };
        let Some(team) = team else {
            measure();
            for l in &mut self.load {
                *l = Load::ZERO;
            }
            let beams = self.disc.beams.iter().zip(&self.stiffness);
            for (k, ((b, (stiff, th)), broken)) in beams.zip(&mut self.broken).enumerate() {
                if *broken {
                    continue;
                }
                let (i, j) = (b.i as usize, b.j as usize);
                match beam_item(&self.params, b, stiff, th, &self.rec[i], &self.rec[j]) {
                    BeamItem::Holds(o) => {
                        self.load[i].f += o.f;
                        self.load[j].f -= o.f;
                        self.load[i].t += o.t_i;
                        self.load[j].t += o.t_j;
                    }
                    BeamItem::Breaks(energy) => {
                        *broken = true;
                        self.e_broken += energy;
                        self.breaks.push(Break {
                            beam: k as u32,
                            i: b.i,
                            j: b.j,
                            t,
                            step: self.step,
                        });
                    }
                }
            }
            return;
        };
        let (p, stiffness) = (&self.params, &self.stiffness);
        for_chunks_beside(
            Some(team),
            beams.len(),
            &mut self.beam_out[..],
            &mut self.scratch,
            &|first, out: &mut [BeamOut], s| {
                s.breaks.clear();
                let range = first..first + out.len();
                let items = beams[range.clone()].iter().zip(&stiffness[range.clone()]);
                for (k, ((b, (stiff, th)), o)) in range.zip(items.zip(out)) {
                    if broken[k] {
                        continue;
                    }
                    let (ri, rj) = (&rec[b.i as usize], &rec[b.j as usize]);
                    match beam_item(p, b, stiff, th, ri, rj) {
                        BeamItem::Holds(load) => *o = load,
                        BeamItem::Breaks(energy) => s.breaks.push((k as u32, energy)),
                    }
                }
            },
            measure,
        );
        for s in &self.scratch {
            for &(k, energy) in &s.breaks {
                let b = &self.disc.beams[k as usize];
                self.broken[k as usize] = true;
                self.e_broken += energy;
                self.breaks.push(Break {
                    beam: k,
                    i: b.i,
                    j: b.j,
                    t,
                    step: self.step,
                });
            }
        }
        self.beam_loads(team);
    }

    /// Every polygon's load from its intact beams' records in `beam_out`, summed in
    /// beam order as the one-thread loop adds them (the loads start from zero here).
    fn beam_loads(&mut self, team: &Team) {
        let (inc_start, inc) = (&self.inc_start, &self.inc);
        let (broken, out) = (&self.broken, &self.beam_out);
        for_chunks(
            Some(team),
            self.load.len(),
            &mut self.load[..],
            &mut self.scratch,
            &|first, load: &mut [Load], _| {
                for (q, l) in load.iter_mut().enumerate() {
                    let p = first + q;
                    let mut acc = Load::ZERO;
                    for &e in &inc[inc_start[p] as usize..inc_start[p + 1] as usize] {
                        let k = (e >> 1) as usize;
                        if broken[k] {
                            continue;
                        }
                        let o = &out[k];
                        if e & 1 == 0 {
                            acc.f += o.f;
                            acc.t += o.t_i;
                        } else {
                            acc.f -= o.f;
                            acc.t += o.t_j;
                        }
                    }
                    *l = acc;
                }
            },
        );
    }

    /// The contacts of the candidate pairs, added to the loads in pair order (on a
    /// team: each chunk lists its contacts, added after in chunk order).
    fn contact_forces(&mut self, team: Option<&Team>) {
        let (rec, verts, broken, law) = (&self.rec, &self.verts, &self.broken, &self.law);
        let add = |load: &mut [Load], h: &Hit| {
            let (i, j) = (h.i as usize, h.j as usize);
            load[j].f += h.f;
            load[i].f -= h.f;
            load[j].t += h.t_j;
            load[i].t -= h.t_i;
        };
        let pairs = &mut self.neighbors.pairs[..];
        let Some(team) = team else {
            let clip = &mut self.scratch[0].clip;
            for pair in pairs {
                if let Some(h) = pair_item(law, pair, rec, verts, broken, clip) {
                    add(&mut self.load, &h);
                }
            }
            return;
        };
        for_chunks(
            Some(team),
            pairs.len(),
            pairs,
            &mut self.scratch,
            &|_, pairs: &mut [Pair], s| {
                s.hits.clear();
                for pair in pairs {
                    if let Some(h) = pair_item(law, pair, rec, verts, broken, &mut s.clip) {
                        s.hits.push(h);
                    }
                }
            },
        );
        for s in &self.scratch {
            for h in &s.hits {
                add(&mut self.load, h);
            }
        }
    }

    /// The plate's loads, then the correction of every degree of freedom with the
    /// loads of the step; copies positions and velocities out of the integrator state
    /// (into `pos`, `psi` and the records), leaving the rotations and world vertices
    /// stale: what the end of a step needs (the observables read positions and
    /// velocities; the next step's forces start from its own prediction).
    fn plate_and_correct(&mut self, team: Option<&Team>, scheme: Integrator) {
        let (ep, gp) = (self.params.plate_modulus, self.params.plate_damping);
        let h = 0.5 * self.dt * self.dt;
        let inv_dt = 1.0 / self.dt;
        let (mass, inertia, verts) = (&self.mass, &self.inertia, &self.verts);
        let (rigid, gamma) = (self.rigid.as_ref(), self.params.internal_damping);
        let parts = (
            (&mut self.g[..], &mut self.load[..]),
            &mut self.rec[..],
            (&mut self.pos[..], &mut self.psi[..]),
        );
        for_chunks(
            team,
            mass.len(),
            parts,
            &mut self.scratch,
            &|first, ((g, load), rec, (pos, psi)), s| {
                s.plate.clear();
                s.damped.clear();
                let range = first..first + g.len();
                let statics = mass[range.clone()].iter().zip(&inertia[range]);
                let out = rec.iter_mut().zip(pos.iter_mut().zip(psi.iter_mut()));
                let state = g.iter_mut().zip(load.iter_mut()).zip(statics);
                for (k, ((([x, y, p], l), (m, inertia)), (r, (pos, psi)))) in
                    state.zip(out).enumerate()
                {
                    if r.x.y - r.r_bound < 0.0 {
                        if let Some((f, c, _)) = plate_contact(&body(r, verts), ep, gp) {
                            s.plate.push(f);
                            l.f.y += f;
                            l.t += (c.x - r.x.x) * f;
                        }
                    }
                    if let Some((dv, dw)) =
                        rigid.and_then(|rm| rm.relative(first + k, r.x, r.v, r.omega))
                    {
                        l.f -= dv * (gamma * *m);
                        l.t -= dw * (gamma * *inertia);
                        s.damped
                            .push(gamma * (*m * dv.norm_squared() + *inertia * dw * dw));
                    }
                    let a = l.f / *m;
                    correct(scheme, x, a.x, h);
                    correct(scheme, y, a.y, h);
                    correct(scheme, p, l.t / *inertia, h);
                    let c = Vec2::new(x[0], y[0]);
                    *pos = c;
                    *psi = p[0];
                    (r.x, r.v, r.omega) =
                        (c, Vec2::new(x[1] * inv_dt, y[1] * inv_dt), p[1] * inv_dt);
                }
            },
        );
        let mut total = 0.0;
        let mut touching = false;
        let mut power = 0.0;
        for s in &self.scratch {
            for &f in &s.plate {
                touching = true;
                total += f;
            }
            for &q in &s.damped {
                power += q;
            }
        }
        self.plate_force = total;
        self.touching = touching;
        self.e_damped += power * self.dt;
    }

    /// Kinetic energy of the current state, erg.
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len() {
            let r = &self.rec[i];
            e += self.mass[i] * r.v.norm_squared() + self.inertia[i] * r.omega.powi(2);
        }
        0.5 * e
    }

    /// Total linear momentum, g cm/s.
    pub fn momentum(&self) -> Vec2 {
        self.rec
            .iter()
            .zip(&self.mass)
            .map(|(r, m)| r.v * *m)
            .fold(Vec2::zeros(), |a, b| a + b)
    }

    /// Total angular momentum about the origin, g cm^2/s.
    pub fn angular_momentum(&self) -> f64 {
        (0..self.len())
            .map(|i| {
                let (x, v) = (self.pos[i], self.rec[i].v);
                self.mass[i] * (x.x * v.y - x.y * v.x) + self.inertia[i] * self.rec[i].omega
            })
            .sum()
    }

    /// All energies of the current state (not used in the step loop).
    pub fn energies(&mut self) -> Energies {
        self.update_kinematics();
        let eb = self.params.beam_modulus;
        let mut e = Energies {
            kinetic: self.kinetic_energy(),
            broken: self.e_broken,
            damped: self.e_damped,
            ..Default::default()
        };
        for (k, b) in self.disc.beams.iter().enumerate() {
            if self.broken[k] {
                continue;
            }
            let (ri, rj) = (&self.rec[b.i as usize], &self.rec[b.j as usize]);
            let load = beam_load(b, &self.stiffness[k].0, rj.x - ri.x, ri.rot, rj.rot);
            e.beams += beam_energy(b, &load, eb);
        }
        for k in 0..self.neighbors.pairs.len() {
            let pair = self.neighbors.pairs[k];
            let (a, b) = (
                body(&self.rec[pair.i as usize], &self.verts),
                body(&self.rec[pair.j as usize], &self.verts),
            );
            let mut state = pair.state;
            state.edge = 0;
            let law = ContactLaw {
                damping: 0.0,
                friction: 0.0,
                with_energy: true,
                ..self.law
            };
            if let Some(c) = polygon_contact(
                &law,
                &a,
                &b,
                &pair.consts,
                &mut state,
                false,
                &mut Default::default(),
            ) {
                e.contacts += c.energy;
            }
        }
        for i in 0..self.len() {
            let b = body(&self.rec[i], &self.verts);
            if let Some((_, _, area)) = plate_contact(&b, self.params.plate_modulus, 0.0) {
                let w = 2.0 * self.r_bound[i];
                e.plate += self.params.plate_modulus * area * area / (2.0 * self.r_eq[i] * w);
            }
        }
        e
    }

    /// Whether the state is finite.
    pub fn is_finite(&self) -> bool {
        self.pos.iter().all(|p| p.x.is_finite() && p.y.is_finite())
            && self
                .rec
                .iter()
                .all(|r| r.v.x.is_finite() && r.v.y.is_finite() && r.omega.is_finite())
    }

    /// Which beams are broken.
    pub fn broken(&self) -> &[bool] {
        &self.broken
    }

    /// The polygons' centres of mass, cm.
    pub fn positions(&self) -> &[Vec2] {
        &self.pos
    }

    /// The polygons' masses, g.
    pub fn masses(&self) -> &[f64] {
        &self.mass
    }

    /// The polygons' moments of inertia about their centres, g cm^2.
    pub fn inertias(&self) -> &[f64] {
        &self.inertia
    }

    fn snapshot(&self) -> Snapshot {
        let mut s = Snapshot::default();
        self.fill_snapshot(&mut s);
        s
    }

    /// Writes the current state into `s`, reusing its buffers (no allocation once
    /// they are large enough). Reads the state only.
    pub fn fill_snapshot(&self, s: &mut Snapshot) {
        s.t = self.t;
        s.step = self.step;
        let fill = |v: &mut Vec<f64>, it: &mut dyn Iterator<Item = f64>| {
            v.clear();
            v.extend(it);
        };
        fill(&mut s.x, &mut self.pos.iter().map(|p| p.x));
        fill(&mut s.y, &mut self.pos.iter().map(|p| p.y));
        fill(&mut s.psi, &mut self.psi.iter().copied());
        fill(&mut s.vx, &mut self.rec.iter().map(|r| r.v.x));
        fill(&mut s.vy, &mut self.rec.iter().map(|r| r.v.y));
        fill(&mut s.omega, &mut self.rec.iter().map(|r| r.omega));
        s.broken.clear();
        s.broken.extend(self.breaks.iter().map(|b| b.beam));
    }
}

/// The frame hook of [`simulate_frames`]: called with the state and the beams broken
/// so far (in the order they broke, with their times).
pub type FrameHook<'a> = dyn FnMut(&Snapshot, &[Break]) + 'a;

/// Runs one impact from the initial state until the stop rule (docs/MODEL.md section 3)
/// and returns its observables.
pub fn simulate(params: &Params, opts: &RunOptions) -> Result<RunResult, SimError> {
    simulate_frames(params, opts, &mut |_, _| {})
}

/// [`simulate`], handing frames to `on_frame` as it goes: the state at step 0, every
/// [`RunOptions::frame_every`] steps and at the last step (none if `frame_every` is 0).
/// The hook only reads: the results are bit for bit those of [`simulate`]. Its frame
/// buffer is reused, so the step loop allocates nothing for it either.
pub fn simulate_frames(
    params: &Params,
    opts: &RunOptions,
    on_frame: &mut FrameHook,
) -> Result<RunResult, SimError> {
    let started = Instant::now();
    let mut w = World::with_threads(params, opts.threads)?;
    let frame_every = opts.frame_every;
    let mut frame = Snapshot::default();
    if frame_every > 0 {
        w.fill_snapshot(&mut frame);
        on_frame(&frame, &w.breaks);
    }
    let m_total: f64 = w.mass.iter().sum();
    let e0 = 0.5 * m_total * params.v0 * params.v0;
    let quiet = params.quiet_window_s();
    let max_time = params.max_time_s();
    let every = params.series_every as u64;
    let mut series = Vec::new();
    let mut snapshots = Vec::new();
    let mut snap_times: Vec<f64> = opts.snapshots.clone();
    snap_times.sort_by(f64::total_cmp);
    let mut next_snap = 0;
    let mut t_first_contact: Option<f64> = None;
    let (mut f_max, mut t_f_max) = (0.0, 0.0);
    let mut ek_mark = (0.0, w.kinetic_energy());
    let sample = |w: &World| Sample {
        t: w.t,
        plate_force: w.plate_force,
        e_kinetic: w.kinetic_energy(),
        n_broken: w.breaks.len() as u32,
    };
    series.push(sample(&w));
    let diverged = |w: &World, reason: String| SimError::Diverged {
        step: w.step,
        t: w.t,
        reason,
    };
    let stop = loop {
        w.step();
        if w.plate_force > f_max {
            f_max = w.plate_force;
            t_f_max = w.t;
        }
        if t_first_contact.is_none() && w.touching {
            t_first_contact = Some(w.t);
            ek_mark = (w.t, w.kinetic_energy());
        }
        while next_snap < snap_times.len() && w.t >= snap_times[next_snap] {
            snapshots.push(w.snapshot());
            next_snap += 1;
        }
        if frame_every > 0 && w.step % frame_every == 0 {
            w.fill_snapshot(&mut frame);
            on_frame(&frame, &w.breaks);
        }
        if w.step % every == 0 {
            let s = sample(&w);
            if !s.e_kinetic.is_finite() || !w.is_finite() {
                return Err(diverged(&w, "non-finite state".into()));
            }
            if s.e_kinetic > 1.5 * e0 {
                return Err(diverged(
                    &w,
                    format!(
                        "kinetic energy {:.3e} erg exceeds 1.5 E0 = {:.3e} erg",
                        s.e_kinetic,
                        1.5 * e0
                    ),
                ));
            }
            series.push(s);
        }
        if w.t >= max_time {
            break StopReason::MaxTime;
        }
        let Some(tc) = t_first_contact else { continue };
        let last_break = w.breaks.last().map_or(tc, |b| b.t.max(tc));
        if w.t - last_break < quiet {
            continue;
        }
        if !w.touching {
            break StopReason::LeftPlate;
        }
        if w.t - ek_mark.0 >= 0.5 * quiet {
            let ek = w.kinetic_energy();
            if (ek - ek_mark.1).abs() < 0.01 * e0 {
                break StopReason::Settled;
            }
            ek_mark = (w.t, ek);
        }
    };
    if !w.is_finite() {
        return Err(diverged(&w, "non-finite state".into()));
    }
    if series.last().is_none_or(|s| s.t < w.t) {
        series.push(sample(&w));
    }
    if frame_every > 0 && w.step % frame_every != 0 {
        w.fill_snapshot(&mut frame);
        on_frame(&frame, &w.breaks);
    }

    // Observables.
    let labels = label_fragments(&w.mass, &w.disc.beams, &w.broken);
    let pos: Vec<[f64; 2]> = w.pos.iter().map(|p| [p.x, p.y]).collect();
    let vel: Vec<[f64; 2]> = w.rec.iter().map(|r| [r.v.x, r.v.y]).collect();
    let fragments = fragment_table(&labels, &w.mass, &pos, &vel);
    let m_max = fragments.first().map_or(0.0, |f| f.mass);
    let m_2nd = fragments.get(1).map_or(0.0, |f| f.mass);
    let moment_1: f64 = fragments.iter().skip(1).map(|f| f.mass).sum();
    let moment_2: f64 = fragments.iter().skip(1).map(|f| f.mass * f.mass).sum();
    let n_beams = w.disc.beams.len() as u32;
    let n_broken = w.breaks.len() as u32;
    let wall = started.elapsed().as_secs_f64();
    Ok(RunResult {
        params: params.clone(),
        model_version: MODEL_VERSION,
        n_polygons: w.len() as u32,
        n_beams,
        n_broken,
        damage_ratio: if n_beams > 0 {
            n_broken as f64 / n_beams as f64
        } else {
            0.0
        },
        n_fragments: fragments.len() as u32,
        m_total,
        m_max,
        m_2nd,
        moment_1,
        moment_2,
        m_avg: if moment_1 > 0.0 {
            moment_2 / moment_1
        } else {
            0.0
        },
        e0,
        e_kinetic_final: w.kinetic_energy(),
        e_broken: w.e_broken,
        plate_force_max: f_max,
        t_plate_force_max: t_f_max,
        t_first_contact: t_first_contact.unwrap_or(0.0),
        steps: w.step,
        dt: w.dt,
        t_end: w.t,
        stop_reason: stop,
        wall_seconds: wall,
        polygon_steps_per_second: w.len() as f64 * w.step as f64 / wall.max(1e-9),
        fragments,
        series,
        breaks: w.breaks.clone(),
        polygon_fragment: labels,
        snapshots,
    })
}
