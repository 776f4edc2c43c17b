//! Why the probe last reset, kept across the reset in a RAM word that the
//! start-up code leaves alone (`.uninit`: not zeroed, not loaded; RAM
//! keeps its contents over a system reset), and the resets themselves: a fault, a
//! panic or a request records its reason there and asks for a system reset
//! (SYSRESETREQ). A board whose watchdog warns before it resets (mps2-an386's,
//! through the NMI) records the watchdog here; one whose watchdog only resets
//! (the STM32F4's IWDG) reads it from its reset flags.
//!
//! The word is written with a magic value and the reason's complement beside it,
//! so that RAM at power-on (zero in QEMU, random on silicon) reads as a power-on.
//! At boot [`take`] reads the reason and leaves [`Cause::Unknown`] in its place:
//! a reset that nobody recorded (the reset pin, a debugger) reads as unknown.

use core::mem::MaybeUninit;
use core::ptr::{addr_of, addr_of_mut};
use cortex_m_rt::{exception, ExceptionFrame};

/// Why the probe reset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Cause {
    /// Power came on (no reason was kept).
    PowerOn = 0,
    /// The serve loop stopped feeding the watchdog.
    Watchdog = 1,
    /// A HardFault (a bus or usage fault escalated).
    HardFault = 2,
    /// The firmware panicked.
    Panic = 3,
    /// The firmware asked for it (a system reset request).
    Software = 4,
    /// A reset that recorded no reason.
    Unknown = 5,
}

impl Cause {
    fn from_code(code: u32) -> Option<Self> {
        Some(match code {
            0 => Cause::PowerOn,
            1 => Cause::Watchdog,
            2 => Cause::HardFault,
            3 => Cause::Panic,
            4 => Cause::Software,
            5 => Cause::Unknown,
            _ => return None,
        })
    }
}

const MAGIC: u32 = 0x5253_5452; // "RSTR"

/// The kept reason: the magic, the cause, its complement.
#[link_section = ".uninit.mwd_reset_cause"]
static mut KEPT: MaybeUninit<[u32; 3]> = MaybeUninit::uninit();

/// Records `cause` as the next boot's reason (a board's watchdog early warning).
pub fn store(cause: Cause) {
    let code = cause as u32;
    // SAFETY: a word of `.uninit` that only this module touches, written with
    // volatile stores (an exception handler may write it while nothing else runs).
    unsafe {
        let p = addr_of_mut!(KEPT) as *mut u32;
        p.write_volatile(MAGIC);
        p.add(1).write_volatile(code);
        p.add(2).write_volatile(!code);
    }
}

/// The reason of the reset that started this boot (once, at boot: it leaves
/// [`Cause::Unknown`] for the next reset to replace).
pub fn take() -> Cause {
    // SAFETY: as in `store`; any bit pattern is a valid `u32`.
    let [magic, code, check] = unsafe {
        let p = addr_of!(KEPT) as *const u32;
        [
            p.read_volatile(),
            p.add(1).read_volatile(),
            p.add(2).read_volatile(),
        ]
    };
    let cause = match Cause::from_code(code) {
        Some(c) if magic == MAGIC && check == !code => c,
        _ => Cause::PowerOn,
    };
    store(Cause::Unknown);
    cause
}

/// Records `cause` and resets the probe (SYSRESETREQ: in QEMU, a system reset of
/// the whole machine).
pub fn restart(cause: Cause) -> ! {
    store(cause);
    cortex_m::peripheral::SCB::sys_reset()
}

/// A fault the firmware cannot recover from: reset, saying so.
#[exception]
unsafe fn HardFault(_frame: &ExceptionFrame) -> ! {
    restart(Cause::HardFault)
}
