-- Schema 4: units. `runs.t_contact` is renamed `t_first_contact`, which it is: the
-- time of the first contact with the plate (not a contact duration). And every column
-- of every table and view is described, with its unit, in the table `columns`:
--   SELECT name, unit, description FROM columns WHERE tbl = 'runs';
-- Units are CGS (cm, g, s, dyn, erg; angles in degrees); `-` is a pure number, a
-- count, an id, a flag or text; times of day are ISO 8601 UTC text. The comments
-- below repeat the units of each table, for readers of the schema. A test checks
-- that `columns` names every column of every table and view, and nothing else.

DROP VIEW campaign_points;
DROP VIEW run_points;
ALTER TABLE runs RENAME COLUMN t_contact TO t_first_contact;

-- Parameters + observables of every finished job, with v_n and the specific energy
-- (units: those of `jobs` and `runs`; specific_energy in erg/g).
CREATE VIEW run_points AS
SELECT
    j.key, j.model_version, j.radius, j.v0, j.theta, j.seed, j.vn,
    r.n_polygons, r.n_beams, r.n_broken, r.damage_ratio, r.n_fragments,
    r.m_total, r.m_max, r.m_2nd, r.moment_1, r.moment_2, r.m_avg,
    r.e0, r.e_kinetic_final, r.e_broken, r.plate_force_max, r.t_plate_force_max,
    r.t_first_contact, r.steps, r.dt, r.t_end, r.stop_reason, r.wall_seconds,
    r.polygon_steps_per_second,
    r.e0 / r.m_total AS specific_energy,
    r.run_id
FROM jobs j JOIN runs r ON r.key = j.key;

-- run_points with the campaign(s) each job belongs to.
CREATE VIEW campaign_points AS
SELECT cj.campaign, p.*
FROM campaign_jobs cj JOIN run_points p ON p.key = cj.key;

-- One row per column of every table and view: its unit (CGS; `-`: none) and meaning.
CREATE TABLE columns (
    tbl         TEXT NOT NULL,  -- table or view
    name        TEXT NOT NULL,  -- column
    unit        TEXT NOT NULL,  -- CGS unit, `-` for none, `ISO 8601 UTC` for a time of day
    description TEXT NOT NULL,
    PRIMARY KEY (tbl, name)
) WITHOUT ROWID;


-- campaigns:
--   name         -
--   description  -
--   spec_file    -
--   spec_json    -
--   model_json   -
--   created_at   ISO 8601 UTC
--   updated_at   ISO 8601 UTC
INSERT INTO columns (tbl, name, unit, description) VALUES
    ('campaigns', 'name', '-', 'campaign name (the spec''s `name`)'),
    ('campaigns', 'description', '-', 'free text from the spec'),
    ('campaigns', 'spec_file', '-', 'the spec file it was registered from, as given'),
    ('campaigns', 'spec_json', '-', 'the checked spec, every axis expanded (JSON)'),
    ('campaigns', 'model_json', '-', 'the identity of its model: the [model] and [output] settings and the names of the swept keys (JSON)'),
    ('campaigns', 'created_at', 'ISO 8601 UTC', 'when it was first registered'),
    ('campaigns', 'updated_at', 'ISO 8601 UTC', 'when it was last registered');

-- campaign_jobs:
--   campaign  -
--   key       -
--   position  -
INSERT INTO columns (tbl, name, unit, description) VALUES
    ('campaign_jobs', 'campaign', '-', 'campaign name'),
    ('campaign_jobs', 'key', '-', 'job key'),
    ('campaign_jobs', 'position', '-', 'index of the job in the campaign''s sweep order');

-- jobs:
--   key            -
--   model_version  -
--   radius         cm
--   v0             cm/s
--   theta          deg
--   seed           -
--   vn             cm/s
--   params_json    -
--   status         -
--   attempts       -
--   error          -
--   host           -
--   pid            -
--   lease_until    s
--   started_at     ISO 8601 UTC
--   finished_at    ISO 8601 UTC
--   wall_seconds   s
--   code_version   -
--   created_at     ISO 8601 UTC
INSERT INTO columns (tbl, name, unit, description) VALUES
    ('jobs', 'key', '-', 'blake3 hash (hex) of the canonical parameters and model version'),
    ('jobs', 'model_version', '-', 'model version of the simulator the job is for'),
    ('jobs', 'radius', 'cm', 'disc radius R'),
    ('jobs', 'v0', 'cm/s', 'impact speed'),
    ('jobs', 'theta', 'deg', 'impact angle to the plate (90 = normal impact)'),
    ('jobs', 'seed', '-', 'lattice seed'),
    ('jobs', 'vn', 'cm/s', 'normal impact speed v0 sin(theta)'),
    ('jobs', 'params_json', '-', 'every model parameter, in the units of `shatter params` (JSON)'),
    ('jobs', 'status', '-', 'pending, running, done or failed'),
    ('jobs', 'attempts', '-', 'how many times the job was claimed'),
    ('jobs', 'error', '-', 'why it failed (failed jobs)'),
    ('jobs', 'host', '-', 'host of the last claim'),
    ('jobs', 'pid', '-', 'process id of the last claim'),
    ('jobs', 'lease_until', 's', 'Unix time until which a running claim holds unless renewed'),
    ('jobs', 'started_at', 'ISO 8601 UTC', 'when the last claim started'),
    ('jobs', 'finished_at', 'ISO 8601 UTC', 'when it finished'),
    ('jobs', 'wall_seconds', 's', 'wall-clock time of the run'),
    ('jobs', 'code_version', '-', 'shatter version and git commit of the binary that ran it'),
    ('jobs', 'created_at', 'ISO 8601 UTC', 'when the job was first registered');

-- runs:
--   run_id                    -
--   key                       -
--   model_version             -
--   n_polygons                -
--   n_beams                   -
--   n_broken                  -
--   damage_ratio              -
--   n_fragments               -
--   m_total                   g
--   m_max                     g
--   m_2nd                     g
--   moment_1                  g
--   moment_2                  g^2
--   m_avg                     g
--   e0                        erg
--   e_kinetic_final           erg
--   e_broken                  erg
--   plate_force_max           dyn
--   t_plate_force_max         s
--   t_first_contact           s
--   steps                     -
--   dt                        s
--   t_end                     s
--   stop_reason               -
--   wall_seconds              s
--   polygon_steps_per_second  1/s
INSERT INTO columns (tbl, name, unit, description) VALUES
    ('runs', 'run_id', '-', 'integer id of the run, per database (rows of a run refer to it)'),
    ('runs', 'key', '-', 'job key'),
    ('runs', 'model_version', '-', 'model version that produced the run'),
    ('runs', 'n_polygons', '-', 'number of polygons of the disc'),
    ('runs', 'n_beams', '-', 'number of beams at the start'),
    ('runs', 'n_broken', '-', 'number of broken beams'),
    ('runs', 'damage_ratio', '-', 'damage ratio d = n_broken / n_beams'),
    ('runs', 'n_fragments', '-', 'number of fragments (single polygons count)'),
    ('runs', 'm_total', 'g', 'total mass of the disc'),
    ('runs', 'm_max', 'g', 'mass of the largest fragment'),
    ('runs', 'm_2nd', 'g', 'mass of the second-largest fragment (0 with one fragment)'),
    ('runs', 'moment_1', 'g', 'M1: sum of the fragment masses without the largest'),
    ('runs', 'moment_2', 'g^2', 'M2: sum of the squared fragment masses without the largest'),
    ('runs', 'm_avg', 'g', 'average fragment mass M2/M1 (0 with one fragment)'),
    ('runs', 'e0', 'erg', 'impact energy m_total v0^2 / 2'),
    ('runs', 'e_kinetic_final', 'erg', 'kinetic energy at the end'),
    ('runs', 'e_broken', 'erg', 'elastic energy lost with the broken beams'),
    ('runs', 'plate_force_max', 'dyn', 'largest total plate force (the disc is 1 cm thick)'),
    ('runs', 't_plate_force_max', 's', 'time of the largest plate force, from the start of the run'),
    ('runs', 't_first_contact', 's', 'time of the first contact with the plate, from the start of the run (schema 1 to 3: t_contact)'),
    ('runs', 'steps', '-', 'number of time steps'),
    ('runs', 'dt', 's', 'time step'),
    ('runs', 't_end', 's', 'simulated time at the end'),
    ('runs', 'stop_reason', '-', 'why the run stopped (settled, left_plate, max_time)'),
    ('runs', 'wall_seconds', 's', 'wall-clock time of the simulation'),
    ('runs', 'polygon_steps_per_second', '1/s', 'polygons times steps per wall-clock second');

-- fragment_rows:
--   run_id      -
--   idx         -
--   mass        g
--   n_polygons  -
--   x           cm
--   y           cm
--   vx          cm/s
--   vy          cm/s
INSERT INTO columns (tbl, name, unit, description) VALUES
    ('fragment_rows', 'run_id', '-', 'the run (runs.run_id)'),
    ('fragment_rows', 'idx', '-', 'rank of the fragment by mass, 0 = the largest'),
    ('fragment_rows', 'mass', 'g', 'fragment mass'),
    ('fragment_rows', 'n_polygons', '-', 'polygons in the fragment'),
    ('fragment_rows', 'x', 'cm', 'centre of mass, horizontal, at the end'),
    ('fragment_rows', 'y', 'cm', 'centre of mass, height above the plate, at the end'),
    ('fragment_rows', 'vx', 'cm/s', 'centre-of-mass velocity, horizontal, at the end'),
    ('fragment_rows', 'vy', 'cm/s', 'centre-of-mass velocity, vertical (up), at the end');

-- series_rows:
--   run_id       -
--   idx          -
--   t            s
--   plate_force  dyn
--   e_kinetic    erg
--   n_broken     -
INSERT INTO columns (tbl, name, unit, description) VALUES
    ('series_rows', 'run_id', '-', 'the run (runs.run_id)'),
    ('series_rows', 'idx', '-', 'sample number'),
    ('series_rows', 't', 's', 'simulated time'),
    ('series_rows', 'plate_force', 'dyn', 'total plate force'),
    ('series_rows', 'e_kinetic', 'erg', 'kinetic energy'),
    ('series_rows', 'n_broken', '-', 'beams broken so far');

-- break_rows:
--   run_id  -
--   idx     -
--   beam    -
--   i       -
--   j       -
--   t       s
--   step    -
INSERT INTO columns (tbl, name, unit, description) VALUES
    ('break_rows', 'run_id', '-', 'the run (runs.run_id)'),
    ('break_rows', 'idx', '-', 'order of breaking, 0 = first'),
    ('break_rows', 'beam', '-', 'beam index'),
    ('break_rows', 'i', '-', 'polygon at one end'),
    ('break_rows', 'j', '-', 'polygon at the other end'),
    ('break_rows', 't', 's', 'simulated time of the break'),
    ('break_rows', 'step', '-', 'time step of the break');

-- The views `fragments`, `series` and `breaks`: the rows of `fragment_rows`,
-- `series_rows` and `break_rows` with the job key instead of the run id.
INSERT INTO columns (tbl, name, unit, description)
SELECT v.view, c.name, c.unit, c.description
FROM (SELECT 'fragments' AS view, 'fragment_rows' AS tbl
      UNION ALL SELECT 'series', 'series_rows'
      UNION ALL SELECT 'breaks', 'break_rows') v
JOIN columns c ON c.tbl = v.tbl AND c.name != 'run_id';
INSERT INTO columns (tbl, name, unit, description) VALUES
    ('fragments', 'key', '-', 'job key'),
    ('series', 'key', '-', 'job key'),
    ('breaks', 'key', '-', 'job key');

-- run_points: the job's parameter columns and the run's observables, as in `jobs` and
-- `runs`, and specific_energy (erg/g); campaign_points: the same with the campaign.
INSERT INTO columns (tbl, name, unit, description)
SELECT 'run_points', name, unit, description FROM columns
WHERE tbl = 'jobs' AND name IN ('key', 'model_version', 'radius', 'v0', 'theta', 'seed', 'vn');
INSERT INTO columns (tbl, name, unit, description)
SELECT 'run_points', name, unit, description FROM columns
WHERE tbl = 'runs' AND name NOT IN ('key', 'model_version');
INSERT INTO columns (tbl, name, unit, description) VALUES
    ('run_points', 'specific_energy', 'erg/g', 'specific impact energy e0 / m_total = v0^2 / 2');
INSERT INTO columns (tbl, name, unit, description)
SELECT 'campaign_points', name, unit, description FROM columns WHERE tbl = 'run_points';
INSERT INTO columns (tbl, name, unit, description) VALUES
    ('campaign_points', 'campaign', '-', 'campaign name');

-- job_params: every model parameter (units as `shatter params` prints them).
INSERT INTO columns (tbl, name, unit, description) VALUES
    ('job_params', 'key', '-', 'job key'),
    ('job_params', 'model_version', '-', 'model version of the job'),
    ('job_params', 'radius', 'cm', 'disc radius R'),
    ('job_params', 'v0', 'cm/s', 'impact speed'),
    ('job_params', 'theta', 'deg', 'impact angle to the plate (90 = normal impact)'),
    ('job_params', 'seed', '-', 'seed of the random lattice (the seed alone decides the lattice)'),
    ('job_params', 'polygon_size', 'cm', 'side a of the lattice cells, the typical polygon size'),
    ('job_params', 'disorder', '-', 'disorder xi of the vectorizable random lattice'),
    ('job_params', 'min_cell_fraction', '-', 'clipped boundary pieces smaller than this fraction of a^2 are dropped'),
    ('job_params', 'circle_segments', '-', 'sides of the polygon that approximates the disc boundary'),
    ('job_params', 'density', 'g/cm^3', 'density rho of the polygons (1 cm thick)'),
    ('job_params', 'young_modulus', 'dyn/cm^2', 'Young''s modulus E of the polygons (contact stiffness)'),
    ('job_params', 'beam_modulus', 'dyn/cm^2', 'Young''s modulus E_b of the beams'),
    ('job_params', 'plate_modulus', 'dyn/cm^2', 'stiffness E_p of the plate contact'),
    ('job_params', 'eps_th', '-', 'breaking threshold of the beam''s axial strain (the Weibull scale when weibull_k > 0)'),
    ('job_params', 'theta_th', 'deg', 'breaking threshold of the beam''s end rotation (the Weibull scale when weibull_k > 0)'),
    ('job_params', 'weibull_k', '-', 'Weibull shape of per-beam thresholds; 0 = every beam has eps_th and theta_th'),
    ('job_params', 'tension_only', '-', 'only stretching counts towards the strain term of the breaking rule'),
    ('job_params', 'breaking', '-', 'whether beams may break at all (false for elastic tests)'),
    ('job_params', 'friction', '-', 'Coulomb friction coefficient between polygons (the plate is frictionless)'),
    ('job_params', 'tangential_ratio', '-', 'tangential spring of the friction, as a fraction of E x 1 cm'),
    ('job_params', 'contact_damping', '1/s', 'normal damping rate of polygon contacts (force -gamma_n m_eff v_n)'),
    ('job_params', 'plate_damping', '1/s', 'vertical damping rate of the plate contact (force -gamma_p m v_y)'),
    ('job_params', 'beam_damping', '1/s', 'damping rate of the beams, on the relative velocity of their ends'),
    ('job_params', 'integrator', '-', 'time integration: Gear''s 5th-order predictor-corrector or velocity Verlet'),
    ('job_params', 'dt', 's', 'time step; 0 = automatic, dt_factor / omega_max'),
    ('job_params', 'dt_factor', '-', 'safety factor of the automatic time step'),
    ('job_params', 'force', '-', 'accept a dt or dt_factor above the stability bound'),
    ('job_params', 'quiet_window', 's', 'stop once no beam has broken for this long; 0 = 6 R / c'),
    ('job_params', 'max_time', 's', 'hard limit of simulated time; 0 = 60 R / c'),
    ('job_params', 'series_every', 'steps', 'steps between two time-series samples');

-- columns: this table.
INSERT INTO columns (tbl, name, unit, description) VALUES
    ('columns', 'tbl', '-', 'table or view'),
    ('columns', 'name', '-', 'column'),
    ('columns', 'unit', '-', 'CGS unit of the column, `-` for none, `ISO 8601 UTC` for a time of day'),
    ('columns', 'description', '-', 'what the column holds');
