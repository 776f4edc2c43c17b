//! The stack high-water mark: the free RAM between the statics and the stack is
//! painted with a pattern, and the lowest overwritten word shows how deep the
//! stack has ever been.

const STACK_PAINT: u32 = 0xA5A5_A5A5;

extern "C" {
    static mut __sheap: u32;
    static _stack_start: u32;
}

/// Fills the free RAM below the stack (up to 512 bytes under the current stack
/// pointer) with the pattern.
pub fn paint() {
    let bottom = core::ptr::addr_of_mut!(__sheap);
    let sp = cortex_m::register::msp::read() as usize;
    let mut p = bottom;
    while (p as usize) < sp - 512 {
        // SAFETY: [__sheap, sp − 512) is unused RAM between the statics and the stack.
        unsafe {
            p.write_volatile(STACK_PAINT);
            p = p.add(1);
        }
    }
}

/// Bytes of stack ever used since [`paint`]: from the top down to the lowest
/// unpainted word.
pub fn high_water() -> usize {
    let bottom = core::ptr::addr_of_mut!(__sheap) as *const u32;
    let top = core::ptr::addr_of!(_stack_start) as usize;
    let mut p = bottom;
    // SAFETY: reads of the RAM painted above; stops at the first overwritten word.
    while unsafe { p.read_volatile() } == STACK_PAINT && (p as usize) < top {
        p = unsafe { p.add(1) };
    }
    top - p as usize
}
