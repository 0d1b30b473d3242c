//! Panic containment around third-party parsing code.
//!
//! The `rinex` crate can panic on corrupt input (slicing out of range in the CRINEX decompressor, for
//! example). Library code here must never panic on input, so calls into it run under
//! [`std::panic::catch_unwind`]. The default panic hook would still print the message on stderr, so
//! while at least one call is in progress the process-wide hook is replaced by a filter that stays
//! silent for panics on the threads inside [`catch_panic`] and forwards every other panic to the hook
//! that was installed before; when the last call ends, that very hook is put back.
//!
//! The panic hook is process state by nature: the bookkeeping needed to share it between threads (a
//! count of calls in progress and the saved hook, behind a lock held only while swapping, plus a
//! per-thread "inside" counter) is the one piece of shared state in this crate. Concurrent reads
//! (base and rover on two threads) do not serialise.

use std::cell::Cell;
use std::panic::{self, AssertUnwindSafe, PanicHookInfo};
use std::sync::{Arc, Mutex};

type Hook = Box<dyn Fn(&PanicHookInfo<'_>) + Sync + Send + 'static>;

/// (calls in progress, the hook installed before the first of them).
static SAVED: Mutex<(usize, Option<Arc<Hook>>)> = Mutex::new((0, None));

thread_local! {
    /// Depth of `catch_panic` calls on this thread.
    static INSIDE: Cell<u32> = const { Cell::new(0) };
}

fn enter() {
    let mut saved = SAVED.lock().unwrap_or_else(|p| p.into_inner());
    if saved.0 == 0 {
        let previous: Arc<Hook> = Arc::new(panic::take_hook());
        let forward = previous.clone();
        panic::set_hook(Box::new(move |info| {
            if INSIDE.with(|d| d.get()) == 0 {
                forward(info);
            }
        }));
        saved.1 = Some(previous);
    }
    saved.0 += 1;
}

fn leave() {
    let mut saved = SAVED.lock().unwrap_or_else(|p| p.into_inner());
    saved.0 = saved.0.saturating_sub(1);
    if saved.0 == 0 {
        if let Some(previous) = saved.1.take() {
            // Dropping our filter releases its reference: the saved hook is then the only owner.
            drop(panic::take_hook());
            match Arc::try_unwrap(previous) {
                Ok(hook) => panic::set_hook(hook),
                Err(shared) => panic::set_hook(Box::new(move |info| shared(info))),
            }
        }
    }
}

/// Runs `f`, turning a panic into `Err(message)`, without panic output on stderr.
pub(crate) fn catch_panic<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    enter();
    INSIDE.with(|d| d.set(d.get() + 1));
    let result = panic::catch_unwind(AssertUnwindSafe(f));
    INSIDE.with(|d| d.set(d.get() - 1));
    leave();
    result.map_err(|payload| {
        if let Some(s) = payload.downcast_ref::<&str>() {
            (*s).to_string()
        } else if let Some(s) = payload.downcast_ref::<String>() {
            s.clone()
        } else {
            "panic with a non-string payload".to_string()
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn panic_becomes_error_silently_and_the_previous_hook_comes_back() {
        // Installed and checked under the lock so that no other test's catch_panic swaps hooks meanwhile.
        let guard = SAVED.lock().unwrap_or_else(|p| p.into_inner());
        assert_eq!(guard.0, 0);
        let before = panic::take_hook();
        let seen = Arc::new(AtomicUsize::new(0));
        let seen2 = seen.clone();
        panic::set_hook(Box::new(move |_| {
            seen2.fetch_add(1, Ordering::SeqCst);
        }));
        drop(guard);

        assert_eq!(catch_panic(|| -> () { panic!("boom {}", 42) }).unwrap_err(), "boom 42");
        assert_eq!(catch_panic(|| 7).unwrap(), 7);
        assert_eq!(seen.load(Ordering::SeqCst), 0, "silent during the call");
        // A panic on another thread while a call is in progress still reaches the previous hook.
        let r = catch_panic(|| std::thread::spawn(|| panic!("elsewhere")).join().is_err());
        assert_eq!(r, Ok(true));
        assert_eq!(seen.load(Ordering::SeqCst), 1, "other threads' panics are forwarded");
        // After the call the previous hook is back in place.
        let _ = panic::catch_unwind(|| panic!("after"));
        assert_eq!(seen.load(Ordering::SeqCst), 2);

        let _guard = SAVED.lock().unwrap_or_else(|p| p.into_inner());
        panic::set_hook(before);
    }
}
