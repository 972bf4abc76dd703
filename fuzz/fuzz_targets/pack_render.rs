//! Arbitrary bytes as a scene pack; whatever parses is rendered: one frame
//! whole and one band, every vehicle replayed, K and the options from the
//! input, and the band must equal the same rows of the whole frame, as must
//! the frame planned once and streamed band by band into a sink; then every
//! vehicle held still at that time for three frames through a still cache,
//! each frame equal to an uncached render.
//!
//! Input: `[k, flags, frame_lo, frame_hi, band_y0, band_rows, pack...]`.
//! `flags` bit 0: reseal the pack (write its length and CRC) so the fuzzer
//! gets past the checksum to the field checks; bits 1–2: resampler; bit 3:
//! composite onto the buffer's contents instead of the background; bits
//! 4–7: a pixel offset for every instance (far off screen included).
#![no_main]

use lanesprite_core::band::{band_bytes, band_planes, plane_offsets};
use lanesprite_core::checksum::crc32;
use lanesprite_core::lod::Lod;
use lanesprite_core::pack::layout::header;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::plan::FramePlan;
use lanesprite_core::render::{
    render_band, render_band_with, render_frame, render_frame_to, scratch_words, Band,
    RenderOptions, MAX_INSTANCES,
};
use lanesprite_core::resample::Resample;
use lanesprite_core::scenario::{Instance, TimeMap};
use lanesprite_core::still::StillCache;
use libfuzzer_sys::fuzz_target;

const PREFIX: usize = 6;

fuzz_target!(|data: &[u8]| {
    if data.len() < PREFIX {
        return;
    }
    let (ctl, pack) = data.split_at(PREFIX);
    let mut bytes = pack.to_vec();
    let flags = ctl[1];
    let (len_at, crc_at) = (header::TOTAL_BYTES, header::CRC);
    if flags & 1 != 0 && bytes.len() >= crc_at + 4 {
        let n = bytes.len() as u32;
        bytes[len_at..len_at + 4].copy_from_slice(&n.to_le_bytes());
        bytes[crc_at..crc_at + 4].fill(0);
        let c = crc32(&bytes);
        bytes[crc_at..crc_at + 4].copy_from_slice(&c.to_le_bytes());
    }
    let Ok(pack) = ScenePack::parse(&bytes) else {
        return;
    };
    let levels = if ctl[0] == 255 {
        usize::MAX
    } else {
        ctl[0] as usize % 80
    };
    let resample = match (flags >> 1) & 3 {
        0 => Resample::Nearest,
        1 => Resample::Bilinear,
        _ => Resample::Bicubic,
    };
    // Level of detail when `k` has bit 6 set: a threshold from the frame's
    // low byte (0 is no threshold).
    let lod = if ctl[0] & 0x40 != 0 {
        Lod::new(f32::from(ctl[2]) * 16.0)
    } else {
        None
    };
    let opts = RenderOptions {
        levels,
        resample,
        fill_background: flags & 8 == 0,
        lod,
        cull_hidden: true,
        group_models: true,
    };
    let offset = match flags >> 4 {
        0 => (0, 0),
        1 => (i32::MAX, i32::MIN),
        2 => (i32::MIN, i32::MAX),
        3 => (-(1 << 16) * 5000, 0),
        n => ((n as i32 - 8) << 18, (n as i32 - 12) << 17),
    };
    let frame = u16::from_le_bytes([ctl[2], ctl[3]]) as u64;
    let instances: Vec<Instance> = (0..pack.vehicle_count().min(MAX_INSTANCES) as u16)
        .map(|v| {
            let mut i = Instance::replay(v, 0, 0);
            i.offset = offset;
            i
        })
        .collect();

    let (layout, w, h) = (pack.layout(), pack.width(), pack.height());
    let mut scratch = vec![0i32; scratch_words(&pack)];
    let mut whole = vec![0x55u8; layout.frame_bytes(w, h)];
    render_frame(&pack, &instances, frame, &opts, &mut whole, &mut scratch)
        .expect("a parsed pack renders");

    // Hidden-surface removal changes no byte.
    let mut every = vec![0x55u8; layout.frame_bytes(w, h)];
    let all = RenderOptions {
        cull_hidden: false,
        ..opts
    };
    render_frame(&pack, &instances, frame, &all, &mut every, &mut scratch)
        .expect("a parsed pack renders");
    assert!(whole == every, "culling hidden pixels changed the frame");

    // Nor does drawing one model's instances together: back to front only.
    let mut depth = vec![0x55u8; layout.frame_bytes(w, h)];
    let back_to_front = RenderOptions {
        group_models: false,
        ..opts
    };
    render_frame(
        &pack,
        &instances,
        frame,
        &back_to_front,
        &mut depth,
        &mut scratch,
    )
    .expect("a parsed pack renders");
    assert!(whole == depth, "grouping models changed the frame");

    let y0 = ctl[4] as usize % h;
    let y1 = y0 + 1 + ctl[5] as usize % (h - y0);
    let mut band = vec![0x55u8; band_bytes(layout, w, h, y0, y1)];
    render_band(
        &pack,
        &instances,
        frame,
        &opts,
        Band {
            y0,
            y1,
            data: &mut band,
        },
        &mut scratch,
    )
    .expect("a parsed pack renders a band");

    // The band is the same rows of the whole frame.
    let off = plane_offsets(layout, w, h);
    for bp in band_planes(layout, w, h, y0, y1) {
        assert_eq!(
            band[bp.span()],
            whole[bp.frame_span(off[bp.plane])],
            "plane {}, rows {:?}",
            bp.plane,
            bp.rows
        );
    }

    // Planned once and streamed in bands of `y1 - y0` rows: the bands of
    // the whole frame, one after another (onto the background only: a
    // stream has no incoming frame).
    if opts.fill_background {
        let plan = FramePlan::<MAX_INSTANCES>::of(&pack, &instances, frame).expect("plans");
        let rows = y1 - y0;
        let mut buf = vec![0u8; band_bytes(layout, w, h, 0, rows)];
        let mut out: Vec<u8> = Vec::new();
        render_frame_to(
            &pack,
            &plan,
            &opts,
            rows,
            &mut buf,
            &mut scratch,
            None,
            &mut out,
        )
        .expect("a parsed pack streams");
        let (mut at, mut b0) = (0, 0);
        while b0 < h {
            let b1 = (b0 + rows).min(h);
            for bp in band_planes(layout, w, h, b0, b1) {
                let got = &out[at + bp.offset..at + bp.offset + bp.len()];
                assert!(
                    got == &whole[bp.frame_span(off[bp.plane])],
                    "streamed band {b0}"
                );
            }
            at += band_bytes(layout, w, h, b0, b1);
            b0 = b1;
        }
        assert_eq!(at, out.len());
    }

    // Held still: the cache fills on the second frame and serves the third.
    let still: Vec<Instance> = instances
        .iter()
        .map(|i| Instance {
            time: TimeMap::new(0, (frame as i64) << 16, 0, &[]).expect("no events"),
            ..i.clone()
        })
        .collect();
    let slot = StillCache::slot_words_for(&pack, w.min(256), h.min(256));
    let mut cache = StillCache::new(slot, still.len().max(1));
    let mut arena = vec![0i16; cache.words()];
    for f in frame..frame + 3 {
        let mut plain = vec![0x55u8; layout.frame_bytes(w, h)];
        render_frame(&pack, &still, f, &opts, &mut plain, &mut scratch).expect("renders");
        let mut cached = vec![0x55u8; layout.frame_bytes(w, h)];
        render_band_with(
            &pack,
            &still,
            f,
            &opts,
            Band {
                y0: 0,
                y1: h,
                data: &mut cached,
            },
            &mut scratch,
            Some((&mut cache, &mut arena)),
        )
        .expect("renders with the still cache");
        assert!(plain == cached, "frame {f}: the still cache changed bytes");
    }
});
