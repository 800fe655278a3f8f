-- Schema 6: the model key `internal_damping` (damping of every fragment's internal
-- motion, 1/s) joins the view of the model parameters. Jobs stored before the key
-- existed have no such entry in `params_json`: they ran without it, and read 0.
DROP VIEW job_params;
CREATE VIEW job_params AS
SELECT
    key,
    model_version,
    json_extract(params_json, '$.radius') AS radius,
    json_extract(params_json, '$.v0') AS v0,
    json_extract(params_json, '$.theta') AS theta,
    json_extract(params_json, '$.seed') AS seed,
    json_extract(params_json, '$.polygon_size') AS polygon_size,
    json_extract(params_json, '$.disorder') AS disorder,
    json_extract(params_json, '$.min_cell_fraction') AS min_cell_fraction,
    json_extract(params_json, '$.circle_segments') AS circle_segments,
    json_extract(params_json, '$.density') AS density,
    json_extract(params_json, '$.young_modulus') AS young_modulus,
    json_extract(params_json, '$.beam_modulus') AS beam_modulus,
    json_extract(params_json, '$.plate_modulus') AS plate_modulus,
    json_extract(params_json, '$.eps_th') AS eps_th,
    json_extract(params_json, '$.theta_th') AS theta_th,
    json_extract(params_json, '$.weibull_k') AS weibull_k,
    json_extract(params_json, '$.tension_only') AS tension_only,
    json_extract(params_json, '$.breaking') AS breaking,
    json_extract(params_json, '$.friction') AS friction,
    json_extract(params_json, '$.tangential_ratio') AS tangential_ratio,
    json_extract(params_json, '$.contact_damping') AS contact_damping,
    json_extract(params_json, '$.plate_damping') AS plate_damping,
    json_extract(params_json, '$.beam_damping') AS beam_damping,
    coalesce(json_extract(params_json, '$.internal_damping'), 0.0) AS internal_damping,
    json_extract(params_json, '$.integrator') AS integrator,
    json_extract(params_json, '$.dt') AS dt,
    json_extract(params_json, '$.dt_factor') AS dt_factor,
    json_extract(params_json, '$.force') AS force,
    json_extract(params_json, '$.quiet_window') AS quiet_window,
    json_extract(params_json, '$.max_time') AS max_time,
    json_extract(params_json, '$.series_every') AS series_every
FROM jobs;

INSERT INTO columns (tbl, name, unit, description) VALUES
    ('job_params', 'internal_damping', '1/s', 'damping rate of each fragment''s internal motion (rigid motions undamped)');
