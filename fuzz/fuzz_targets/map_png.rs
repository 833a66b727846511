//! DARE-format PNG maps: decoding, pooling and the start rule (`pcdp_map::MapFile::decode`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(map) = pcdp_map::MapFile::decode(data, Path::new("fuzz.png")) {
        // A decoded map must re-encode to pixels of its own size.
        let (w, h, pixels) = map.to_pixels();
        assert_eq!(pixels.len(), (w * h) as usize);
    }
});
