//! Panic containment around third-party parsing code.
//!
//! The `rinex` crate can panic on corrupt input (slicing out of range in the CRINEX decompressor, for
//! example). Library code here must never panic on input, so calls into it run under
//! [`std::panic::catch_unwind`], with the process-wide panic hook replaced by a silent one for the
//! duration of the call (the default hook would print the panic message on stderr) and restored after.

use std::panic::{self, AssertUnwindSafe};
use std::sync::Mutex;

/// Serialises hook swaps: the panic hook is process-wide, so two threads swapping it at once could
/// restore each other's hook. The lock only orders the swaps; it holds no data.
static HOOK_LOCK: Mutex<()> = Mutex::new(());

/// Runs `f`, turning a panic into `Err(message)`. The default panic output is suppressed during the
/// call and the previous hook is restored afterwards (also when `f` panics).
pub(crate) fn catch_panic<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    let _lock = HOOK_LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let previous = panic::take_hook();
    panic::set_hook(Box::new(|_| {}));
    let result = panic::catch_unwind(AssertUnwindSafe(f));
    panic::set_hook(previous);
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
    #[test]
    fn panic_becomes_error_and_hook_is_restored() {
        let r: Result<(), String> = catch_panic(|| panic!("boom {}", 42));
        assert_eq!(r.unwrap_err(), "boom 42");
        assert_eq!(catch_panic(|| 7).unwrap(), 7);
        // The hook in place after the call is the one that was there before (not the silent one):
        // a panic under a fresh catch_unwind (outside catch_panic) still reaches a hook we can observe.
        let seen = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let seen2 = seen.clone();
        let _lock = HOOK_LOCK.lock().unwrap_or_else(|p| p.into_inner());
        let before = panic::take_hook();
        panic::set_hook(Box::new(move |_| seen2.store(true, std::sync::atomic::Ordering::SeqCst)));
        drop(_lock);
        let _ = catch_panic(|| panic!("silent"));
        assert!(!seen.load(std::sync::atomic::Ordering::SeqCst), "hook must be silenced during the call");
        let _ = panic::catch_unwind(|| panic!("after"));
        assert!(seen.load(std::sync::atomic::Ordering::SeqCst), "previous hook must be restored");
        let _lock = HOOK_LOCK.lock().unwrap_or_else(|p| p.into_inner());
        panic::set_hook(before);
    }
}
