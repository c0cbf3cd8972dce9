//! Hostile fixture: a component built against `explorllm:plugin@0.2.0`
//! (see `wit/plugin.wit` here). The host speaks 0.1.0 and must refuse it
//! before instantiation with the version limit.

// wit-bindgen's generated glue uses `unsafe` for the canonical ABI.
#![allow(unsafe_code, missing_docs)]

wit_bindgen::generate!({ path: "wit", world: "exploration-policy" });

use explorllm::plugin::types::PluginInfo as Info;

struct WrongVersion;

impl Guest for WrongVersion {
    fn info() -> Info {
        Info {
            name: "hostile-wrong-version".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: "targets explorllm:plugin@0.2.0".into(),
        }
    }

    fn configure(_settings: String) -> Result<(), String> {
        Ok(())
    }
}

export!(WrongVersion);
