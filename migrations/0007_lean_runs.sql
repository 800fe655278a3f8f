-- Schema 7: lean exports. `shatter export --lean` keeps the `break_rows` and
-- `series_rows` of only the runs that a report can picture (per grid point, the done
-- run of the lowest seed) and leaves out, on purpose, those of the other runs. Each
-- run whose rows were left out has a row here (by `run_id`, mapped by key on merge
-- as the other rows of a run), with the summary of its time series that
-- `shatter report` reads in their stead: the same aggregates the report takes of the
-- stored samples (count, first and last time, smallest kinetic energy and the
-- earliest time it is reached, first and last time of a positive plate force), so
-- that a report of a lean database is the report of the full one. Its break rows
-- were the run's `n_broken`. `merge`, `verify` and `simulate --key` read this table
-- to tell rows left out from rows lost.
CREATE TABLE lean_runs (
    run_id          INTEGER PRIMARY KEY REFERENCES runs (run_id),
    series_samples  INTEGER NOT NULL,
    t_first         REAL,
    t_last          REAL,
    e_kinetic_min   REAL,
    t_e_kinetic_min REAL,
    t_contact_first REAL,
    t_contact_last  REAL
);

-- lean_runs:
--   run_id           -
--   series_samples   -
--   t_first          s
--   t_last           s
--   e_kinetic_min    erg
--   t_e_kinetic_min  s
--   t_contact_first  s
--   t_contact_last   s
INSERT INTO columns (tbl, name, unit, description) VALUES
    ('lean_runs', 'run_id', '-', 'the run whose break and series rows a lean export left out (`runs.run_id`)'),
    ('lean_runs', 'series_samples', '-', 'series rows left out (0: the run had none)'),
    ('lean_runs', 't_first', 's', 'time of the first series sample left out'),
    ('lean_runs', 't_last', 's', 'time of the last series sample left out'),
    ('lean_runs', 'e_kinetic_min', 'erg', 'smallest kinetic energy of the series left out'),
    ('lean_runs', 't_e_kinetic_min', 's', 'earliest sample time with that smallest kinetic energy'),
    ('lean_runs', 't_contact_first', 's', 'first sample time with a positive plate force (NULL: none)'),
    ('lean_runs', 't_contact_last', 's', 'last sample time with a positive plate force (NULL: none)');
