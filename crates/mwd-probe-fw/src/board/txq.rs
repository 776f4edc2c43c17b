//! The transmit queue between the serve loop and the link's UART: a fixed ring buffer that
//! the loop fills with whole frames and that drains whenever the UART's
//! transmitter has room, so that sampling never waits on the link.
//!
//! A frame that does not fit is dropped whole (never half-sent: the host's
//! decoder would lose the next frame with it) and counted. Stream frames keep
//! room for one response of the largest size (`reserve`), so that a back-pressured
//! stream does not crowd out the answer to a request.

use super::link::Link;

/// A ring buffer of `N` bytes of whole frames.
pub struct TxQueue<const N: usize> {
    buf: [u8; N],
    /// Index of the oldest byte.
    head: usize,
    /// Bytes queued.
    len: usize,
    dropped: u32,
}

impl<const N: usize> Default for TxQueue<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> TxQueue<N> {
    /// An empty queue.
    pub const fn new() -> Self {
        Self {
            buf: [0; N],
            head: 0,
            len: 0,
            dropped: 0,
        }
    }

    /// Bytes free.
    pub fn free(&self) -> usize {
        N - self.len
    }

    /// Bytes waiting to be sent.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing waits.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Frames dropped because the queue could not hold them (saturating).
    pub fn dropped(&self) -> u32 {
        self.dropped
    }

    /// Queues `frame` whole if it fits with `reserve` bytes left free; otherwise
    /// drops it and counts it. Returns whether it was queued.
    pub fn push(&mut self, frame: &[u8], reserve: usize) -> bool {
        if frame.len().saturating_add(reserve) > self.free() {
            self.dropped = self.dropped.saturating_add(1);
            return false;
        }
        let tail = (self.head + self.len) % N;
        let (first, second) = frame.split_at(frame.len().min(N - tail));
        if let Some(d) = self.buf.get_mut(tail..tail + first.len()) {
            d.copy_from_slice(first);
        }
        if let Some(d) = self.buf.get_mut(..second.len()) {
            d.copy_from_slice(second);
        }
        self.len += frame.len();
        true
    }

    /// The oldest byte, removed.
    pub fn pop(&mut self) -> Option<u8> {
        if self.len == 0 {
            return None;
        }
        let b = self.buf.get(self.head).copied();
        self.head = (self.head + 1) % N;
        self.len -= 1;
        b
    }

    /// Moves bytes to the UART while its transmitter has room; never waits.
    pub fn pump(&mut self, uart: &mut Link) {
        while !self.is_empty() && uart.tx_ready() {
            if let Some(b) = self.pop() {
                uart.send_now(b);
            }
        }
    }

    /// An [`embedded_io::Write`] that queues each `write` as one whole frame (or
    /// drops it), keeping `reserve` bytes free.
    pub fn frames(&mut self, reserve: usize) -> FrameSink<'_, N> {
        FrameSink { q: self, reserve }
    }
}

/// See [`TxQueue::frames`]. `mwd_hal::link::MessageWriter` hands a frame over in
/// one `write_all`, which is one `write` here since it always reports the whole
/// buffer taken (queued or dropped).
pub struct FrameSink<'a, const N: usize> {
    q: &'a mut TxQueue<N>,
    reserve: usize,
}

impl<const N: usize> embedded_io::ErrorType for FrameSink<'_, N> {
    type Error = core::convert::Infallible;
}

impl<const N: usize> embedded_io::Write for FrameSink<'_, N> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        self.q.push(buf, self.reserve);
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
}
