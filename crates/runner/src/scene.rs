//! Scene files (`scenes/*.toml`): the serde format, validation with file:line:col errors.
