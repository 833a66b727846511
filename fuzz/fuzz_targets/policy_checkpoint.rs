//! Policy checkpoints as the Rust runtime reads them (`pcdp_policy::checkpoint::Checkpoint::parse`
//! and the network built from it): any bytes are a clear error or a network, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.safetensors");
    if let Ok(ck) = pcdp_policy::checkpoint::Checkpoint::parse(path, data) {
        let _ = pcdp_policy::Network::from_checkpoint(ck);
    }
});
