-- Schema 1: campaigns, jobs and their results. Append-only: never edit a migration
-- that has shipped; add NNNN_name.sql instead.

-- A campaign is a named spec; its identity is its model (every parameter but the
-- impact keys). Its sweep may change (extend it): campaign_jobs then follows the
-- latest spec.
CREATE TABLE campaigns (
    name        TEXT PRIMARY KEY,
    description TEXT NOT NULL DEFAULT '',
    spec_file   TEXT NOT NULL,
    spec_json   TEXT NOT NULL,
    model_json  TEXT NOT NULL,
    created_at  TEXT NOT NULL,
    updated_at  TEXT NOT NULL
);

-- One fully resolved parameter set; `key` is the blake3 hash of its canonical JSON.
CREATE TABLE jobs (
    key           TEXT PRIMARY KEY,
    model_version INTEGER NOT NULL,
    radius        REAL NOT NULL,
    v0            REAL NOT NULL,
    theta         REAL NOT NULL,
    seed          INTEGER NOT NULL,
    vn            REAL NOT NULL,
    params_json   TEXT NOT NULL,
    status        TEXT NOT NULL DEFAULT 'pending'
                  CHECK (status IN ('pending', 'running', 'done', 'failed')),
    attempts      INTEGER NOT NULL DEFAULT 0,
    error         TEXT,
    host          TEXT,
    pid           INTEGER,
    lease_until   REAL,
    started_at    TEXT,
    finished_at   TEXT,
    wall_seconds  REAL,
    code_version  TEXT,
    created_at    TEXT NOT NULL
);
CREATE INDEX jobs_status ON jobs (status);
CREATE INDEX jobs_point ON jobs (radius, theta, v0, seed);

CREATE TABLE campaign_jobs (
    campaign TEXT NOT NULL REFERENCES campaigns (name) ON DELETE CASCADE,
    key      TEXT NOT NULL REFERENCES jobs (key),
    position INTEGER NOT NULL,
    PRIMARY KEY (campaign, key)
) WITHOUT ROWID;
CREATE INDEX campaign_jobs_key ON campaign_jobs (key);

-- One row of observables per finished job (names as in `simulate --json`).
CREATE TABLE runs (
    key                      TEXT PRIMARY KEY REFERENCES jobs (key),
    model_version            INTEGER NOT NULL,
    n_polygons               INTEGER NOT NULL,
    n_beams                  INTEGER NOT NULL,
    n_broken                 INTEGER NOT NULL,
    damage_ratio             REAL NOT NULL,
    n_fragments              INTEGER NOT NULL,
    m_total                  REAL NOT NULL,
    m_max                    REAL NOT NULL,
    m_2nd                    REAL NOT NULL,
    moment_1                 REAL NOT NULL,
    moment_2                 REAL NOT NULL,
    m_avg                    REAL NOT NULL,
    e0                       REAL NOT NULL,
    e_kinetic_final          REAL NOT NULL,
    e_broken                 REAL NOT NULL,
    plate_force_max          REAL NOT NULL,
    t_plate_force_max        REAL NOT NULL,
    t_contact                REAL NOT NULL,
    steps                    INTEGER NOT NULL,
    dt                       REAL NOT NULL,
    t_end                    REAL NOT NULL,
    stop_reason              TEXT NOT NULL,
    wall_seconds             REAL NOT NULL,
    polygon_steps_per_second REAL NOT NULL
);

-- Fragments of a run, largest first (idx 0 is the largest).
CREATE TABLE fragments (
    key        TEXT NOT NULL REFERENCES runs (key),
    idx        INTEGER NOT NULL,
    mass       REAL NOT NULL,
    n_polygons INTEGER NOT NULL,
    x          REAL NOT NULL,
    y          REAL NOT NULL,
    vx         REAL NOT NULL,
    vy         REAL NOT NULL,
    PRIMARY KEY (key, idx)
) WITHOUT ROWID;

-- Time-series samples of a run.
CREATE TABLE series (
    key         TEXT NOT NULL REFERENCES runs (key),
    idx         INTEGER NOT NULL,
    t           REAL NOT NULL,
    plate_force REAL NOT NULL,
    e_kinetic   REAL NOT NULL,
    n_broken    INTEGER NOT NULL,
    PRIMARY KEY (key, idx)
) WITHOUT ROWID;

-- Broken beams of a run, in the order they broke.
CREATE TABLE breaks (
    key  TEXT NOT NULL REFERENCES runs (key),
    idx  INTEGER NOT NULL,
    beam INTEGER NOT NULL,
    i    INTEGER NOT NULL,
    j    INTEGER NOT NULL,
    t    REAL NOT NULL,
    step INTEGER NOT NULL,
    PRIMARY KEY (key, idx)
) WITHOUT ROWID;

-- Parameters + observables of every finished job, with v_n and the specific energy.
CREATE VIEW run_points AS
SELECT
    j.key, j.model_version, j.radius, j.v0, j.theta, j.seed, j.vn,
    r.n_polygons, r.n_beams, r.n_broken, r.damage_ratio, r.n_fragments,
    r.m_total, r.m_max, r.m_2nd, r.moment_1, r.moment_2, r.m_avg,
    r.e0, r.e_kinetic_final, r.e_broken, r.plate_force_max, r.t_plate_force_max,
    r.t_contact, r.steps, r.dt, r.t_end, r.stop_reason, r.wall_seconds,
    r.polygon_steps_per_second,
    r.e0 / r.m_total AS specific_energy
FROM jobs j JOIN runs r ON r.key = j.key;

-- run_points with the campaign(s) each job belongs to.
CREATE VIEW campaign_points AS
SELECT cj.campaign, p.*
FROM campaign_jobs cj JOIN run_points p ON p.key = cj.key;
