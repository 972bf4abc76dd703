//! Bare-metal style check of `lanesprite-core` on the host: no std, no
//! alloc, no C runtime. `_start` plans frames 0, 20, 40 and 59 of the replay
//! of the embedded toy pack once each and streams them band by band (16
//! rows, so the frame is only ever built from band buffers) into an
//! `embedded_io::Write` sink that hashes (FNV-1a 64) one plane of the
//! band-after-band stream — once per plane, so the hash is the packed
//! frame's — then writes `frame hash` lines to stdout; then it steps the
//! traffic engine's sample road 10⁵ frames and writes `traffic hash` (its
//! state hash) and `drawn N hash` (the windows its N drawable vehicles are
//! drawn at, placed by the engine's `draw` module) and exits, through raw Linux syscalls, the only `unsafe` here.
#![no_std]
#![no_main]

use core::arch::asm;
use core::convert::Infallible;
use lanesprite_core::band::{band_bytes, band_planes};
use lanesprite_core::checksum::Fnv64;
use lanesprite_core::frame::Layout;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::plan::FramePlan;
use lanesprite_core::render::{render_frame_to, scratch_words, RenderOptions};
use lanesprite_core::scenario::Instance;

static PACK: &[u8] = include_bytes!("../../fixtures/toy/toy-yuv420.lspk");

/// Band rows rendered at a time.
const BAND: usize = 16;
/// Scratch words: enough for common widths up to 128 and frames up to 256 wide.
const SCRATCH: usize = 8 * 128 + 256;
/// Band buffer bytes: 16 rows of a 256-wide 4:2:0 frame.
const BAND_BYTES: usize = 256 * BAND * 3 / 2;
/// Instances on screen at most (the plan's capacity).
const MAX_ON_SCREEN: usize = 8;

fn sys_write(fd: usize, buf: &[u8]) {
    // SAFETY: write(2) reads `buf.len()` bytes from a valid slice; the
    // kernel clobbers rcx and r11, declared below.
    unsafe {
        asm!("syscall", inlateout("rax") 1usize => _, in("rdi") fd, in("rsi") buf.as_ptr(),
             in("rdx") buf.len(), lateout("rcx") _, lateout("r11") _, options(nostack));
    }
}

fn sys_exit(code: usize) -> ! {
    // SAFETY: exit_group(2) does not return.
    unsafe {
        asm!("syscall", in("rax") 231usize, in("rdi") code, options(noreturn, nostack));
    }
}

fn hex(v: u64, out: &mut [u8; 16]) {
    for (i, o) in out.iter_mut().enumerate() {
        let d = ((v >> (60 - 4 * i)) & 0xF) as u8;
        *o = if d < 10 { b'0' + d } else { b'a' + d - 10 };
    }
}

/// A row sink that hashes the bytes of one plane of a band-after-band
/// stream (bands of `rows` rows, each band plane after plane) and skips the
/// others: where a device would send the rows out.
struct PlaneHash {
    layout: Layout,
    width: usize,
    height: usize,
    rows: usize,
    plane: usize,
    /// The band being received and how many of its bytes came.
    y0: usize,
    at: usize,
    hash: Fnv64,
}

impl PlaneHash {
    fn new(pack: &ScenePack<'_>, rows: usize, plane: usize, hash: Fnv64) -> PlaneHash {
        PlaneHash {
            layout: pack.layout(),
            width: pack.width(),
            height: pack.height(),
            rows,
            plane,
            y0: 0,
            at: 0,
            hash,
        }
    }
}

impl embedded_io::ErrorType for PlaneHash {
    type Error = Infallible;
}

impl embedded_io::Write for PlaneHash {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        let (l, w, h) = (self.layout, self.width, self.height);
        let mut rest = buf;
        while !rest.is_empty() && self.y0 < h {
            let y1 = (self.y0 + self.rows).min(h);
            let n = band_bytes(l, w, h, self.y0, y1);
            let take = (n - self.at).min(rest.len());
            if let Some(bp) = band_planes(l, w, h, self.y0, y1).nth(self.plane) {
                // The part of this write that falls in the plane's span.
                let span = bp.span();
                let lo = span.start.max(self.at) - self.at;
                let hi = span.end.min(self.at + take).saturating_sub(self.at);
                if lo < hi {
                    self.hash.update(&rest[lo..hi]);
                }
            }
            self.at += take;
            rest = &rest[take..];
            if self.at == n {
                self.y0 = y1;
                self.at = 0;
            }
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}

fn run() -> usize {
    let Ok(pack) = ScenePack::parse(PACK) else {
        return 2;
    };
    let (layout, w, h) = (pack.layout(), pack.width(), pack.height());
    if scratch_words(&pack) > SCRATCH || band_bytes(layout, w, h, 0, BAND) > BAND_BYTES {
        return 3;
    }
    let all: [Instance; 8] = core::array::from_fn(|v| Instance::replay(v as u16, 0, 0));
    let inst = &all[..pack.vehicle_count().min(8)];
    let mut scratch = [0i32; SCRATCH];
    let mut band = [0u8; BAND_BYTES];
    let mut plan = FramePlan::<MAX_ON_SCREEN>::new();
    for f in [0u64, 20, 40, 59] {
        if plan.update(&pack, inst, f).is_err() {
            return 4;
        }
        // Hash the frame in the same order as a packed frame: plane by
        // plane, streaming the frame once per plane.
        let mut hash = Fnv64::new();
        for p in 0..layout.planes() {
            let mut sink = PlaneHash::new(&pack, BAND, p, hash);
            let opts = RenderOptions::default();
            if render_frame_to(
                &pack,
                &plan,
                &opts,
                BAND,
                &mut band,
                &mut scratch,
                None,
                &mut sink,
            )
            .is_err()
            {
                return 5;
            }
            hash = sink.hash;
        }
        let mut line = [b' '; 40];
        let mut n = 0;
        let mut digits = [0u8; 20];
        let mut d = 0;
        let mut v = f;
        loop {
            digits[d] = b'0' + (v % 10) as u8;
            d += 1;
            v /= 10;
            if v == 0 {
                break;
            }
        }
        while d > 0 {
            d -= 1;
            line[n] = digits[d];
            n += 1;
        }
        n += 1;
        let mut hx = [0u8; 16];
        hex(hash.finish(), &mut hx);
        line[n..n + 16].copy_from_slice(&hx);
        n += 16;
        line[n] = b'\n';
        sys_write(1, &line[..n + 1]);
    }
    traffic()
}

/// Endless traffic with no host: the engine on its sample road, 10⁵ frames.
fn traffic() -> usize {
    use lanesprite_traffic::{sample, Traffic};
    let Ok(road) = sample::road() else { return 5 };
    let made: Result<Traffic<'_>, _> = Traffic::new(&road, &sample::config(1));
    let Ok(mut t) = made else { return 6 };
    for _ in 0..100_000 {
        t.step();
    }
    let mut line = *b"traffic 0000000000000000\n";
    let mut hx = [0u8; 16];
    hex(t.state_hash(), &mut hx);
    line[8..24].copy_from_slice(&hx);
    sys_write(1, &line);
    // Where it is drawn: the engine's placement, no host either.
    let (n, drawn) = sample::drawn_hash(&t);
    sys_write(1, b"drawn ");
    let mut num = [0u8; 20];
    let mut k = num.len();
    let mut x = n;
    loop {
        k -= 1;
        num[k] = b'0' + (x % 10) as u8;
        x /= 10;
        if x == 0 {
            break;
        }
    }
    sys_write(1, &num[k..]);
    sys_write(1, b" ");
    hex(drawn, &mut hx);
    sys_write(1, &hx);
    sys_write(1, b"\n");
    0
}

/// Entry point: the kernel jumps here with no runtime at all and a 16-byte
/// aligned stack; a call pushes 8 more, which is what Rust code expects.
#[unsafe(naked)]
#[no_mangle]
pub extern "C" fn _start() -> ! {
    core::arch::naked_asm!("xor ebp, ebp", "and rsp, -16", "call {main}", "ud2", main = sym main);
}

extern "C" fn main() -> ! {
    sys_exit(run())
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    sys_exit(101)
}

/// The prebuilt libcore's unwind tables reference this symbol even with
/// panic = "abort"; nothing ever calls it.
#[no_mangle]
pub extern "C" fn rust_eh_personality() {}

// Without a C library the compiler's calls to the memory intrinsics need a
// definition. Volatile accesses keep these loops from being recognised as
// the very intrinsics they define.

/// `memcpy(3)`.
#[no_mangle]
pub unsafe extern "C" fn memcpy(dst: *mut u8, src: *const u8, n: usize) -> *mut u8 {
    for i in 0..n {
        // SAFETY: the caller guarantees `n` valid, non-overlapping bytes.
        unsafe { core::ptr::write_volatile(dst.add(i), core::ptr::read_volatile(src.add(i))) };
    }
    dst
}

/// `memmove(3)`.
#[no_mangle]
pub unsafe extern "C" fn memmove(dst: *mut u8, src: *const u8, n: usize) -> *mut u8 {
    if (dst as usize) < (src as usize) {
        for i in 0..n {
            // SAFETY: the caller guarantees `n` valid bytes at both; copying
            // forwards is correct when dst is below src.
            unsafe { core::ptr::write_volatile(dst.add(i), core::ptr::read_volatile(src.add(i))) };
        }
    } else {
        for i in (0..n).rev() {
            // SAFETY: as above, backwards when dst is above src.
            unsafe { core::ptr::write_volatile(dst.add(i), core::ptr::read_volatile(src.add(i))) };
        }
    }
    dst
}

/// `memset(3)`.
#[no_mangle]
pub unsafe extern "C" fn memset(dst: *mut u8, c: i32, n: usize) -> *mut u8 {
    for i in 0..n {
        // SAFETY: the caller guarantees `n` writable bytes.
        unsafe { core::ptr::write_volatile(dst.add(i), c as u8) };
    }
    dst
}

/// `memcmp(3)`.
#[no_mangle]
pub unsafe extern "C" fn memcmp(a: *const u8, b: *const u8, n: usize) -> i32 {
    for i in 0..n {
        // SAFETY: the caller guarantees `n` readable bytes at both.
        let (x, y) = unsafe {
            (
                core::ptr::read_volatile(a.add(i)),
                core::ptr::read_volatile(b.add(i)),
            )
        };
        if x != y {
            return x as i32 - y as i32;
        }
    }
    0
}

/// `bcmp(3)`.
#[no_mangle]
pub unsafe extern "C" fn bcmp(a: *const u8, b: *const u8, n: usize) -> i32 {
    // SAFETY: same contract as memcmp.
    unsafe { memcmp(a, b, n) }
}
