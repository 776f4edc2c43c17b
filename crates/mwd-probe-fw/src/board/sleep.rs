//! Sleeping between conversions (WFI), and the share of time spent awake.
//!
//! The serve loop sleeps whenever it has nothing to do; TIMER0 (DRDY) and
//! UART0's interrupts wake it. The sleep is entered with interrupts masked, after
//! a last look for work, so that an interrupt that came just before it is not
//! slept through (WFI wakes on a pending interrupt even while it is masked; its
//! handler runs once the mask is lifted, after the time asleep is counted).
//!
//! SysTick measures both times: awake time is the time not inside WFI, handlers
//! included. Under QEMU `-icount` SysTick follows the instruction count while
//! the core runs and jumps over the sleep to the next timer event, so the awake
//! ticks are instructions (`ticks · 40 / 2^S`) and the total is the virtual time
//! of the run.

use super::systick;

/// Ticks asleep and in all, since [`DutyCycle::new`].
pub struct DutyCycle {
    asleep: u64,
    total: u64,
    last: u32,
}

impl Default for DutyCycle {
    fn default() -> Self {
        Self::new()
    }
}

impl DutyCycle {
    /// Starts counting now (SysTick must be running).
    pub fn new() -> Self {
        Self {
            asleep: 0,
            total: 0,
            last: systick::now(),
        }
    }

    /// Sleeps until an interrupt is pending, unless `busy` (asked with
    /// interrupts masked) says there is work. TIMER0's interrupt every
    /// millisecond ends every sleep long before SysTick wraps.
    pub fn sleep(&mut self, busy: impl FnOnce() -> bool) {
        cortex_m::interrupt::free(|_| {
            if busy() {
                return;
            }
            let start = systick::now();
            cortex_m::asm::wfi();
            let end = systick::now();
            self.asleep += u64::from(systick::elapsed(start, end));
            self.account(end);
        });
    }

    /// Counts the time since the last count (call at least every 0.67 s, when
    /// SysTick's 24 bits wrap: the serve loop calls it at every conversion, so a
    /// loop busy catching up loses no wrap).
    pub fn tick(&mut self) {
        self.account(systick::now());
    }

    fn account(&mut self, now: u32) {
        self.total += u64::from(systick::elapsed(self.last, now));
        self.last = now;
    }

    /// Ticks awake and ticks in all so far.
    pub fn awake_and_total(&mut self) -> (u64, u64) {
        self.account(systick::now());
        (self.total - self.asleep.min(self.total), self.total)
    }
}
