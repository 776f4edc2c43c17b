//! The stack high-water mark: the free RAM between the statics and the stack is
//! painted with a pattern, and the lowest overwritten word shows how deep the
//! stack has ever been.
//!
//! Only the top [`WINDOW_BYTES`] below the stack's start are painted and read
//! back: the board has 4 MiB of RAM, and reading all of it back took the serve
//! loop a third of a second (5 M instructions), long enough with a calibration
//! commit to starve the watchdog. A stack deeper than the window reads as the
//! whole window, which is over the RAM target anyway.

const STACK_PAINT: u32 = 0xA5A5_A5A5;

/// The stack depth the mark can see: the RAM target (32 KiB).
pub const WINDOW_BYTES: usize = 32 * 1024;

extern "C" {
    static mut __sheap: u32;
    static _stack_start: u32;
}

/// The lowest word painted: the window's bottom, or the statics' end.
fn bottom() -> *mut u32 {
    let statics = core::ptr::addr_of_mut!(__sheap);
    let top = core::ptr::addr_of!(_stack_start) as usize;
    let window = top.saturating_sub(WINDOW_BYTES) as *mut u32;
    if window > statics {
        window
    } else {
        statics
    }
}

/// Fills the free RAM below the stack (within the window, up to 512 bytes under
/// the current stack pointer) with the pattern.
pub fn paint() {
    let bottom = bottom();
    let sp = cortex_m::register::msp::read() as usize;
    let mut p = bottom;
    while (p as usize) < sp - 512 {
        // SAFETY: [bottom, sp − 512) is unused RAM between the statics and the stack.
        unsafe {
            p.write_volatile(STACK_PAINT);
            p = p.add(1);
        }
    }
}

/// Bytes of stack ever used since [`paint`]: from the top down to the lowest
/// unpainted word.
pub fn high_water() -> usize {
    let bottom = bottom() as *const u32;
    let top = core::ptr::addr_of!(_stack_start) as usize;
    let mut p = bottom;
    // SAFETY: reads of the RAM painted above; stops at the first overwritten word.
    while unsafe { p.read_volatile() } == STACK_PAINT && (p as usize) < top {
        p = unsafe { p.add(1) };
    }
    top - p as usize
}
