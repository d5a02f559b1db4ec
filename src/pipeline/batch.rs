//! Many independent fits side by side (`caricature3d batch`): a small fixed
//! pool of named worker threads takes the items one at a time and the
//! results come back in the items' order, so what a batch writes and
//! reports does not depend on which worker finished first. Each fit then
//! runs on one thread ([`FitSettings::single_thread`], faer sequential), so
//! the workers do not fight over the cores; the results are bit-identical
//! to fitting each item alone (docs/benchmarks.md has the throughput).

use std::collections::BTreeMap;
use std::sync::Mutex;
use std::sync::mpsc::sync_channel;

use crate::fitting::FitSettings;

/// Most workers a batch uses: each holds one fit's working memory.
pub const MAX_WORKERS: usize = 4;

/// The pool's size for `items` items: the machine's cores, at most
/// [`MAX_WORKERS`] and at most one per item (at least 1).
pub fn default_workers(items: usize) -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .min(MAX_WORKERS)
        .min(items)
        .max(1)
}

/// `settings` for fits run `workers` at a time: with more than one worker
/// each fit keeps to its own thread. The fit's result is the same.
pub fn settings_for_workers(settings: &FitSettings, workers: usize) -> FitSettings {
    FitSettings {
        single_thread: settings.single_thread || workers > 1,
        ..settings.clone()
    }
}

/// With more than one worker, turns faer's own (rayon) parallelism off for
/// the process, so each worker's linear algebra stays on its thread (the
/// binary has it off from the start: [`crate::util::sequential_linear_algebra`],
/// as faer's parallel kernels do not give the same bits as its sequential
/// ones; tests/determinism.rs checks the written files).
pub fn limit_linear_algebra_for_workers(workers: usize) {
    if workers > 1 {
        faer::set_global_parallelism(faer::Par::Seq);
    }
}

/// Runs `job` on every item and hands each result to `done` on the calling
/// thread, in the items' order. With `workers <= 1` everything runs on the
/// calling thread, one item after another; otherwise on `workers` named
/// scoped threads (`batch-worker-K`), each taking the next item from a
/// bounded queue when it is free. At most `2 * workers` items are taken
/// ahead of the oldest unfinished one, so results waiting for an earlier
/// item stay bounded too. A panic in `job` stops the pool and is re-raised
/// here after the workers have ended.
pub fn run_in_order<T: Sync, R: Send>(
    items: &[T],
    workers: usize,
    job: impl Fn(&T) -> R + Sync,
    mut done: impl FnMut(&T, R),
) {
    if workers <= 1 || items.len() <= 1 {
        for item in items {
            let result = job(item);
            done(item, result);
        }
        return;
    }
    let window = 2 * workers;
    // Both channels hold `window` entries, so neither side ever blocks on a
    // send: at most `window` items are queued, running or waiting here.
    let (queue_tx, queue_rx) = sync_channel::<usize>(window);
    let queue_rx = Mutex::new(queue_rx);
    let (result_tx, result_rx) = sync_channel::<(usize, std::thread::Result<R>)>(window);
    let job = &job;
    let mut panic = None;
    std::thread::scope(|scope| {
        for k in 0..workers {
            let (queue_rx, result_tx) = (&queue_rx, result_tx.clone());
            std::thread::Builder::new()
                .name(format!("batch-worker-{k}"))
                .spawn_scoped(scope, move || {
                    loop {
                        let next = queue_rx.lock().map(|rx| rx.recv());
                        let Ok(Ok(i)) = next else { break };
                        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                            job(&items[i])
                        }));
                        let failed = result.is_err();
                        if result_tx.send((i, result)).is_err() || failed {
                            break;
                        }
                    }
                })
                .expect("spawn a batch worker");
        }
        drop(result_tx);
        let (mut queued, mut delivered) = (0, 0);
        let mut waiting: BTreeMap<usize, R> = BTreeMap::new();
        while delivered < items.len() {
            while queued < items.len() && queued < delivered + window {
                if queue_tx.send(queued).is_err() {
                    break;
                }
                queued += 1;
            }
            let Ok((i, result)) = result_rx.recv() else {
                break;
            };
            match result {
                Ok(r) => {
                    waiting.insert(i, r);
                }
                Err(payload) => {
                    panic = Some(payload);
                    break;
                }
            }
            while let Some(r) = waiting.remove(&delivered) {
                done(&items[delivered], r);
                delivered += 1;
            }
        }
        // The workers end when the queue closes.
        drop(queue_tx);
    });
    if let Some(payload) = panic {
        std::panic::resume_unwind(payload);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_back_in_order_whatever_finishes_first() {
        let items: Vec<u64> = (0..23).collect();
        let mut seen = Vec::new();
        run_in_order(
            &items,
            3,
            |&i| {
                // Early items take longest, so they finish last.
                std::thread::sleep(std::time::Duration::from_millis((23 - i) % 5));
                (i * i, std::thread::current().name().map(str::to_string))
            },
            |&i, (square, name)| {
                assert_eq!(square, i * i);
                assert!(name.is_some_and(|n| n.starts_with("batch-worker-")));
                seen.push(i);
            },
        );
        assert_eq!(seen, items);
    }

    #[test]
    fn one_worker_runs_on_the_calling_thread() {
        let here = std::thread::current().id();
        let mut count = 0;
        run_in_order(
            &[1, 2, 3],
            1,
            |_| std::thread::current().id(),
            |_, id| {
                assert_eq!(id, here);
                count += 1;
            },
        );
        assert_eq!(count, 3);
    }

    #[test]
    fn a_panicking_job_is_raised_after_the_pool_ends() {
        let items: Vec<u32> = (0..10).collect();
        let caught = std::panic::catch_unwind(|| {
            run_in_order(&items, 2, |&i| assert!(i != 4, "item four"), |_, _| {});
        });
        assert!(caught.is_err());
    }
}
