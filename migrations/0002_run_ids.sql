-- Schema 2: compact results. `runs` gets an integer id (`run_id`), and the rows of a
-- run (fragments, series, breaks) refer to it instead of repeating the 64-character
-- job key in every row. The tables are `fragment_rows`, `series_rows` and
-- `break_rows`; `fragments`, `series` and `breaks` are views with the old columns
-- (`key` first), so queries that join by key work as before; inserting, updating and
-- deleting through them (by key) changes the tables. Or join yourself:
-- `JOIN runs USING (run_id)`.

DROP VIEW campaign_points;
DROP VIEW run_points;
ALTER TABLE runs RENAME TO runs_v1;
ALTER TABLE fragments RENAME TO fragments_v1;
ALTER TABLE series RENAME TO series_v1;
ALTER TABLE breaks RENAME TO breaks_v1;

CREATE TABLE runs (
    run_id                   INTEGER PRIMARY KEY,
    key                      TEXT NOT NULL UNIQUE REFERENCES jobs (key),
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
INSERT INTO runs (
    key, model_version, n_polygons, n_beams, n_broken, damage_ratio, n_fragments,
    m_total, m_max, m_2nd, moment_1, moment_2, m_avg, e0, e_kinetic_final, e_broken,
    plate_force_max, t_plate_force_max, t_contact, steps, dt, t_end, stop_reason,
    wall_seconds, polygon_steps_per_second)
SELECT
    key, model_version, n_polygons, n_beams, n_broken, damage_ratio, n_fragments,
    m_total, m_max, m_2nd, moment_1, moment_2, m_avg, e0, e_kinetic_final, e_broken,
    plate_force_max, t_plate_force_max, t_contact, steps, dt, t_end, stop_reason,
    wall_seconds, polygon_steps_per_second
FROM runs_v1 ORDER BY key;

-- Fragments of a run, largest first (idx 0 is the largest).
CREATE TABLE fragment_rows (
    run_id     INTEGER NOT NULL REFERENCES runs (run_id),
    idx        INTEGER NOT NULL,
    mass       REAL NOT NULL,
    n_polygons INTEGER NOT NULL,
    x          REAL NOT NULL,
    y          REAL NOT NULL,
    vx         REAL NOT NULL,
    vy         REAL NOT NULL,
    PRIMARY KEY (run_id, idx)
) WITHOUT ROWID;
INSERT INTO fragment_rows
SELECT r.run_id, f.idx, f.mass, f.n_polygons, f.x, f.y, f.vx, f.vy
FROM fragments_v1 f JOIN runs r ON r.key = f.key;

-- Time-series samples of a run.
CREATE TABLE series_rows (
    run_id      INTEGER NOT NULL REFERENCES runs (run_id),
    idx         INTEGER NOT NULL,
    t           REAL NOT NULL,
    plate_force REAL NOT NULL,
    e_kinetic   REAL NOT NULL,
    n_broken    INTEGER NOT NULL,
    PRIMARY KEY (run_id, idx)
) WITHOUT ROWID;
INSERT INTO series_rows
SELECT r.run_id, s.idx, s.t, s.plate_force, s.e_kinetic, s.n_broken
FROM series_v1 s JOIN runs r ON r.key = s.key;

-- Broken beams of a run, in the order they broke.
CREATE TABLE break_rows (
    run_id INTEGER NOT NULL REFERENCES runs (run_id),
    idx    INTEGER NOT NULL,
    beam   INTEGER NOT NULL,
    i      INTEGER NOT NULL,
    j      INTEGER NOT NULL,
    t      REAL NOT NULL,
    step   INTEGER NOT NULL,
    PRIMARY KEY (run_id, idx)
) WITHOUT ROWID;
INSERT INTO break_rows
SELECT r.run_id, b.idx, b.beam, b.i, b.j, b.t, b.step
FROM breaks_v1 b JOIN runs r ON r.key = b.key;

DROP TABLE fragments_v1;
DROP TABLE series_v1;
DROP TABLE breaks_v1;
DROP TABLE runs_v1;

-- The rows by job key, as in schema 1.
CREATE VIEW fragments AS
SELECT r.key, f.idx, f.mass, f.n_polygons, f.x, f.y, f.vx, f.vy
FROM fragment_rows f JOIN runs r USING (run_id);
CREATE VIEW series AS
SELECT r.key, s.idx, s.t, s.plate_force, s.e_kinetic, s.n_broken
FROM series_rows s JOIN runs r USING (run_id);
CREATE VIEW breaks AS
SELECT r.key, b.idx, b.beam, b.i, b.j, b.t, b.step
FROM break_rows b JOIN runs r USING (run_id);

CREATE TRIGGER fragments_insert INSTEAD OF INSERT ON fragments BEGIN
    INSERT INTO fragment_rows (run_id, idx, mass, n_polygons, x, y, vx, vy)
    VALUES ((SELECT run_id FROM runs WHERE key = NEW.key), NEW.idx, NEW.mass,
            NEW.n_polygons, NEW.x, NEW.y, NEW.vx, NEW.vy);
END;
CREATE TRIGGER series_insert INSTEAD OF INSERT ON series BEGIN
    INSERT INTO series_rows (run_id, idx, t, plate_force, e_kinetic, n_broken)
    VALUES ((SELECT run_id FROM runs WHERE key = NEW.key), NEW.idx, NEW.t,
            NEW.plate_force, NEW.e_kinetic, NEW.n_broken);
END;
CREATE TRIGGER breaks_insert INSTEAD OF INSERT ON breaks BEGIN
    INSERT INTO break_rows (run_id, idx, beam, i, j, t, step)
    VALUES ((SELECT run_id FROM runs WHERE key = NEW.key), NEW.idx, NEW.beam,
            NEW.i, NEW.j, NEW.t, NEW.step);
END;

CREATE TRIGGER fragments_update INSTEAD OF UPDATE ON fragments BEGIN
    UPDATE fragment_rows SET run_id = (SELECT run_id FROM runs WHERE key = NEW.key),
        idx = NEW.idx, mass = NEW.mass, n_polygons = NEW.n_polygons, x = NEW.x, y = NEW.y, vx = NEW.vx, vy = NEW.vy
    WHERE run_id = (SELECT run_id FROM runs WHERE key = OLD.key) AND idx = OLD.idx;
END;
CREATE TRIGGER fragments_delete INSTEAD OF DELETE ON fragments BEGIN
    DELETE FROM fragment_rows
    WHERE run_id = (SELECT run_id FROM runs WHERE key = OLD.key) AND idx = OLD.idx;
END;
CREATE TRIGGER series_update INSTEAD OF UPDATE ON series BEGIN
    UPDATE series_rows SET run_id = (SELECT run_id FROM runs WHERE key = NEW.key),
        idx = NEW.idx, t = NEW.t, plate_force = NEW.plate_force, e_kinetic = NEW.e_kinetic, n_broken = NEW.n_broken
    WHERE run_id = (SELECT run_id FROM runs WHERE key = OLD.key) AND idx = OLD.idx;
END;
CREATE TRIGGER series_delete INSTEAD OF DELETE ON series BEGIN
    DELETE FROM series_rows
    WHERE run_id = (SELECT run_id FROM runs WHERE key = OLD.key) AND idx = OLD.idx;
END;
CREATE TRIGGER breaks_update INSTEAD OF UPDATE ON breaks BEGIN
    UPDATE break_rows SET run_id = (SELECT run_id FROM runs WHERE key = NEW.key),
        idx = NEW.idx, beam = NEW.beam, i = NEW.i, j = NEW.j, t = NEW.t, step = NEW.step
    WHERE run_id = (SELECT run_id FROM runs WHERE key = OLD.key) AND idx = OLD.idx;
END;
CREATE TRIGGER breaks_delete INSTEAD OF DELETE ON breaks BEGIN
    DELETE FROM break_rows
    WHERE run_id = (SELECT run_id FROM runs WHERE key = OLD.key) AND idx = OLD.idx;
END;

-- Parameters + observables of every finished job, with v_n and the specific energy.
CREATE VIEW run_points AS
SELECT
    j.key, j.model_version, j.radius, j.v0, j.theta, j.seed, j.vn,
    r.n_polygons, r.n_beams, r.n_broken, r.damage_ratio, r.n_fragments,
    r.m_total, r.m_max, r.m_2nd, r.moment_1, r.moment_2, r.m_avg,
    r.e0, r.e_kinetic_final, r.e_broken, r.plate_force_max, r.t_plate_force_max,
    r.t_contact, r.steps, r.dt, r.t_end, r.stop_reason, r.wall_seconds,
    r.polygon_steps_per_second,
    r.e0 / r.m_total AS specific_energy,
    r.run_id
FROM jobs j JOIN runs r ON r.key = j.key;

-- run_points with the campaign(s) each job belongs to.
CREATE VIEW campaign_points AS
SELECT cj.campaign, p.*
FROM campaign_jobs cj JOIN run_points p ON p.key = cj.key;
