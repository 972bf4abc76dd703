//! Arbitrary bytes through the Y4M reader, pulling every frame. Errors are
//! fine; a panic, an out-of-memory or a frame of the wrong shape is not.
#![no_main]

use lanesprite::io::{FrameSource, Y4mSource};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let len = Some(data.len() as u64);
    let Ok(mut src) = Y4mSource::new(data, Path::new("fuzz.y4m"), None, len) else {
        return;
    };
    let info = src.info();
    loop {
        match src.next_frame() {
            Ok(Some(f)) => {
                assert_eq!((f.width, f.height, f.layout), (info.width, info.height, info.layout));
                for (p, plane) in f.planes.iter().enumerate() {
                    let (pw, ph) = info.layout.plane_size(p, info.width, info.height);
                    assert_eq!(plane.len(), pw * ph);
                }
            }
            Ok(None) | Err(_) => break,
        }
    }
});
