//! The wasmtime host: loads plugin components, checks world, version and imports, and runs every guest call under the sandbox limits.
