//! Small shared helpers: hashing, atomic file writes.

use std::io::Write;
use std::path::Path;

/// 64-bit FNV-1a hash (stable across runs and platforms).
#[derive(Clone, Copy, Debug)]
pub struct Fnv64(u64);

impl Default for Fnv64 {
    fn default() -> Self {
        Self::new()
    }
}

impl Fnv64 {
    pub fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    pub fn finish(&self) -> u64 {
        self.0
    }
}

/// XXH64 of a byte slice, seed 0 (stable across runs and platforms; the
/// published algorithm, checked against its reference values in a test):
/// four independent lanes over 32-byte stripes, so it runs at memory speed
/// (a space cache's 126 MB in 15 ms on one core, where the single-chain
/// hash before it took 31 ms, its multiplications waiting on each other).
pub fn hash_bytes(bytes: &[u8]) -> u64 {
    const P1: u64 = 0x9E37_79B1_85EB_CA87;
    const P2: u64 = 0xC2B2_AE3D_27D4_EB4F;
    const P3: u64 = 0x1656_67B1_9E37_79F9;
    const P4: u64 = 0x85EB_CA77_C2B2_AE63;
    const P5: u64 = 0x27D4_EB2F_1656_67C5;
    let round = |acc: u64, input: u64| {
        acc.wrapping_add(input.wrapping_mul(P2))
            .rotate_left(31)
            .wrapping_mul(P1)
    };
    let merge = |h: u64, lane: u64| (h ^ round(0, lane)).wrapping_mul(P1).wrapping_add(P4);
    let word = |c: &[u8]| u64::from_le_bytes(c.try_into().expect("8 bytes"));
    let mut stripes = bytes.chunks_exact(32);
    let mut h = if bytes.len() >= 32 {
        let mut lanes = [P1.wrapping_add(P2), P2, 0, 0u64.wrapping_sub(P1)];
        for stripe in &mut stripes {
            for (lane, c) in lanes.iter_mut().zip(stripe.chunks_exact(8)) {
                *lane = round(*lane, word(c));
            }
        }
        let [v1, v2, v3, v4] = lanes;
        let h = v1
            .rotate_left(1)
            .wrapping_add(v2.rotate_left(7))
            .wrapping_add(v3.rotate_left(12))
            .wrapping_add(v4.rotate_left(18));
        lanes.iter().fold(h, |h, &lane| merge(h, lane))
    } else {
        P5
    };
    h = h.wrapping_add(bytes.len() as u64);
    let mut words = stripes.remainder().chunks_exact(8);
    for c in &mut words {
        h = (h ^ round(0, word(c)))
            .rotate_left(27)
            .wrapping_mul(P1)
            .wrapping_add(P4);
    }
    let mut rest = words.remainder();
    if rest.len() >= 4 {
        let v = u32::from_le_bytes(rest[..4].try_into().expect("4 bytes"));
        h = (h ^ u64::from(v).wrapping_mul(P1))
            .rotate_left(23)
            .wrapping_mul(P2)
            .wrapping_add(P3);
        rest = &rest[4..];
    }
    for &b in rest {
        h = (h ^ u64::from(b).wrapping_mul(P5))
            .rotate_left(11)
            .wrapping_mul(P1);
    }
    h ^= h >> 33;
    h = h.wrapping_mul(P2);
    h ^= h >> 29;
    h = h.wrapping_mul(P3);
    h ^ (h >> 32)
}

/// A hidden temporary file name beside `path` (same folder, so a rename is atomic).
pub fn temporary_sibling(path: &Path) -> std::io::Result<std::path::PathBuf> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let file_name = path
        .file_name()
        .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::InvalidInput, "no file name"))?;
    Ok(dir.join(format!(
        ".{}.tmp{}",
        file_name.to_string_lossy(),
        std::process::id()
    )))
}

/// Writes `path` atomically: the bytes go to a temporary file in the same
/// folder, which is then renamed over `path`. On any error nothing is left
/// at `path` (an older file there stays as it was).
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let tmp = temporary_sibling(path)?;
    let result = (|| {
        let file = std::fs::File::create(&tmp)?;
        let mut buf = std::io::BufWriter::new(file);
        write(&mut buf)?;
        let file = buf.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)?;
        // The rename itself reaches the disk with the folder's entry.
        sync_parent_dir(path);
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Syncs the folder holding `path` (where the platform can; best effort).
fn sync_parent_dir(path: &Path) {
    #[cfg(unix)]
    {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        if let Ok(dir) = std::fs::File::open(dir) {
            let _ = dir.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}

/// `write_atomically` for a byte buffer.
pub fn write_bytes_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomically(path, |w| w.write_all(bytes))
}

/// Turns faer's own (rayon) parallelism off for the process, as the binary
/// does first thing. faer's parallel kernels round differently from its
/// sequential ones (one f32 ulp in a blink target of dev 3 between `fit`
/// and a two-worker `batch`, which ran faer sequentially), and the
/// project's own passes split their work themselves ([`map_parts`],
/// [`join`]), so the written files never depend on how faer schedules.
/// The fit's time did not change (dev 3, release, interleaved: 74-94 ms
/// against 75-82 ms).
pub fn sequential_linear_algebra() {
    faer::set_global_parallelism(faer::Par::Seq);
}

thread_local! {
    /// Set inside [`on_one_thread`]: split passes run on the calling thread.
    static PASSES_ON_ONE_THREAD: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f` with every split pass it makes ([`map_parts`]: the compact
/// basis's blend and pull-back, the space correction's halves) done part
/// after part on this thread instead of one scoped thread per part. The
/// parts and the order their results are combined in stay the same, so the
/// results are bit-identical; what changes is only how many cores one fit
/// uses (a batch runs several fits side by side, one core each).
pub fn on_one_thread<R>(f: impl FnOnce() -> R) -> R {
    struct Restore(bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            PASSES_ON_ONE_THREAD.with(|c| c.set(self.0));
        }
    }
    let _restore = Restore(PASSES_ON_ONE_THREAD.with(|c| c.replace(true)));
    f()
}

/// `(a(), b())`: `b` on a scoped thread named `name` while `a` runs on the
/// calling thread, or both on the calling thread inside [`on_one_thread`].
/// A panic in either is propagated.
pub fn join<A: Send, B: Send>(
    name: &str,
    a: impl FnOnce() -> A,
    b: impl FnOnce() -> B + Send,
) -> (A, B) {
    if PASSES_ON_ONE_THREAD.with(|c| c.get()) {
        return (a(), b());
    }
    std::thread::scope(|scope| {
        let handle = std::thread::Builder::new()
            .name(name.into())
            .spawn_scoped(scope, b)
            .expect("spawn a scoped thread");
        let ra = a();
        let rb = handle
            .join()
            .unwrap_or_else(|e| std::panic::resume_unwind(e));
        (ra, rb)
    })
}

/// `[f(p) for p in parts]`, in order: one named scoped thread per part after
/// the first (which runs on the calling thread), or all on the calling
/// thread inside [`on_one_thread`]. Each part's result depends on that part
/// alone, so the result does not depend on the scheduling.
pub fn map_parts<P: Send, R: Send>(parts: Vec<P>, f: impl Fn(P) -> R + Sync) -> Vec<R> {
    if parts.len() <= 1 || PASSES_ON_ONE_THREAD.with(|c| c.get()) {
        return parts.into_iter().map(f).collect();
    }
    let f = &f;
    std::thread::scope(|scope| {
        let mut parts = parts.into_iter();
        let first = parts.next().expect("at least two parts");
        let handles: Vec<_> = parts
            .map(|p| {
                std::thread::Builder::new()
                    .name("fit-pass".into())
                    .spawn_scoped(scope, move || f(p))
                    .expect("spawn a fit-pass thread")
            })
            .collect();
        let mut out = Vec::with_capacity(handles.len() + 1);
        out.push(f(first));
        for h in handles {
            out.push(h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)));
        }
        out
    })
}

/// `[f(p) for p in parts]`, in order, with the parts dealt round-robin to
/// `threads` threads ([`map_parts`]: part k on thread `k % threads`, each
/// thread's parts one after another). For work that is uneven along the
/// parts (the rows of a texture where the face lies), many small parts
/// dealt this way keep both cores busy where one half each would not.
/// Each part's result depends on that part alone, so the result does not
/// depend on `threads` or the scheduling.
pub fn map_parts_dealt<P: Send, R: Send>(
    parts: Vec<P>,
    threads: usize,
    f: impl Fn(P) -> R + Sync,
) -> Vec<R> {
    let count = parts.len();
    let threads = threads.clamp(1, count.max(1));
    let mut hands: Vec<Vec<P>> = (0..threads).map(|_| Vec::new()).collect();
    for (k, p) in parts.into_iter().enumerate() {
        hands[k % threads].push(p);
    }
    let f = &f;
    let mut done: Vec<std::vec::IntoIter<R>> =
        map_parts(hands, |hand| hand.into_iter().map(f).collect::<Vec<R>>())
            .into_iter()
            .map(Vec::into_iter)
            .collect();
    (0..count)
        .map(|k| done[k % threads].next().expect("one result per part"))
        .collect()
}

/// The threads a split pass may use: the machine's cores, at most 8 (asked
/// once per process: the standard library reads the cgroup's quota files
/// each time).
pub fn pass_threads() -> usize {
    static THREADS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *THREADS.get_or_init(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
            .clamp(1, 8)
    })
}

/// Removes the files in `dir` named `prefix*suffix` whose first `N` bytes
/// `stale` calls stale (a cache written in another format, say); a file
/// that is shorter, cannot be read or cannot be removed is left as it is.
pub fn remove_stale_files<const N: usize>(
    dir: &Path,
    prefix: &str,
    suffix: &str,
    stale: impl Fn(&[u8; N]) -> bool,
) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if !(name.starts_with(prefix) && name.ends_with(suffix)) {
            continue;
        }
        let mut head = [0u8; N];
        let read = std::fs::File::open(entry.path())
            .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head));
        if read.is_ok() && stale(&head) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// For tests: a xorshift64 stream from `seed` (nonzero), each call the
/// next state.
#[cfg(test)]
pub(crate) fn xorshift64(seed: u64) -> impl FnMut() -> u64 {
    let mut state = seed;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    }
}

/// For tests: uniform values in [0, 1) from [`xorshift64`]'s high 53 bits.
#[cfg(test)]
pub(crate) fn uniform_stream(seed: u64) -> impl FnMut() -> f64 {
    let mut next = xorshift64(seed);
    move || (next() >> 11) as f64 / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::{map_parts_dealt, on_one_thread};

    #[test]
    fn dealt_parts_come_back_in_order_for_any_thread_count() {
        for count in 0..12usize {
            let parts: Vec<usize> = (0..count).collect();
            let expected: Vec<usize> = parts.iter().map(|k| k * k + 1).collect();
            for threads in [0, 1, 2, 3, 8, 20] {
                let got = map_parts_dealt(parts.clone(), threads, |k| k * k + 1);
                assert_eq!(got, expected, "{count} parts, {threads} threads");
            }
            let one = on_one_thread(|| map_parts_dealt(parts.clone(), 2, |k| k * k + 1));
            assert_eq!(one, expected);
        }
    }
}

#[cfg(test)]
mod hash_tests {
    use super::hash_bytes;

    #[test]
    fn it_is_xxh64() {
        // The reference implementation's values (python-xxhash 3).
        assert_eq!(hash_bytes(b""), 0xef46_db37_51d8_e999);
        assert_eq!(hash_bytes(b"abc"), 0x44bc_2cf5_ad77_0999);
        let a: Vec<u8> = (0..101u32).map(|k| (k * 37 + 11) as u8).collect();
        assert_eq!(hash_bytes(&a), 0x3038_3413_a6f6_646a);
        let b: Vec<u8> = (0..1000u32).map(|k| (k * 7 + 3) as u8).collect();
        assert_eq!(hash_bytes(&b), 0x5f23_5fa0_33f1_a3fb);
    }

    #[test]
    fn every_flipped_bit_and_every_length_changes_the_hash() {
        let bytes: Vec<u8> = (0..101u32).map(|k| (k * 37 + 11) as u8).collect();
        let base = hash_bytes(&bytes);
        let mut seen = std::collections::HashSet::new();
        for k in 0..bytes.len() * 8 {
            let mut flipped = bytes.clone();
            flipped[k / 8] ^= 1 << (k % 8);
            let h = hash_bytes(&flipped);
            assert_ne!(h, base, "bit {k}");
            assert!(seen.insert(h), "bit {k} collides with another flip");
        }
        for len in 0..bytes.len() {
            assert_ne!(hash_bytes(&bytes[..len]), base, "length {len}");
        }
        // Swapping two words of different lanes is seen too.
        let mut swapped = bytes.clone();
        swapped[..16].rotate_left(8);
        assert_ne!(hash_bytes(&swapped), base);
    }
}
