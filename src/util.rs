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

/// Hash of a byte slice, eight bytes at a time (fast enough for 100 MB caches).
pub fn hash_bytes(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0x9e37_79b9_7f4a_7c15 ^ bytes.len() as u64;
    let mut chunks = bytes.chunks_exact(8);
    for c in &mut chunks {
        let v = u64::from_le_bytes(c.try_into().expect("8 bytes"));
        h = (h ^ v).wrapping_mul(0x0000_0100_0000_01b3).rotate_left(29);
    }
    for &b in chunks.remainder() {
        h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
    }
    h ^ (h >> 31)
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
