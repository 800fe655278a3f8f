-- Schema 5: adaptive refinement (`shatter refine`). The velocities that refinement
-- added to a campaign live here, per (R, theta, model point); every command that
-- expands the campaign's spec adds them to its jobs (with all the spec's seeds), so
-- that `run`, `status`, `report`, `merge` and Slurm shards treat them as spec
-- velocities. The spec file itself is never edited.
CREATE TABLE refinements (
    campaign    TEXT NOT NULL,     -- campaign name
    radius      REAL NOT NULL,     -- cm
    theta       REAL NOT NULL,     -- deg
    model_point TEXT NOT NULL,     -- the swept model keys' values (JSON object; '{}')
    velocity    REAL NOT NULL,     -- cm/s: v0, or v_n where the spec sweeps vn
    axis        TEXT NOT NULL CHECK (axis IN ('v0', 'vn')),
    round       INTEGER NOT NULL,  -- refinement round, 1 = the first
    criterion   TEXT NOT NULL,     -- the criterion in whose bracket it was added
    created_at  TEXT NOT NULL,     -- ISO 8601 UTC
    PRIMARY KEY (campaign, radius, theta, model_point, velocity)
) WITHOUT ROWID;

-- Which round of refinement linked a job to a campaign (0: the spec's own grid).
ALTER TABLE campaign_jobs ADD COLUMN round INTEGER NOT NULL DEFAULT 0;

INSERT INTO columns (tbl, name, unit, description) VALUES
    ('refinements', 'campaign', '-', 'campaign name'),
    ('refinements', 'radius', 'cm', 'disc radius R of the refined group'),
    ('refinements', 'theta', 'deg', 'impact angle of the refined group'),
    ('refinements', 'model_point', '-', 'values of the swept model keys of the refined group (JSON object; {} when none are swept)'),
    ('refinements', 'velocity', 'cm/s', 'the added velocity: v0, or v_n where the spec sweeps vn (see axis)'),
    ('refinements', 'axis', '-', 'v0 or vn: the spec''s velocity axis'),
    ('refinements', 'round', '-', 'refinement round that added it, 1 = the first'),
    ('refinements', 'criterion', '-', 'the critical-point criterion in whose bracket it was added (m2nd_peak, m2_m1_peak, mmax_inflection)'),
    ('refinements', 'created_at', 'ISO 8601 UTC', 'when it was added'),
    ('campaign_jobs', 'round', '-', 'refinement round that linked the job (0: the spec''s own grid)');
