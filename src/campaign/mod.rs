//! Campaign specs: parsing and validation, expansion into jobs, job keys, partitions.
