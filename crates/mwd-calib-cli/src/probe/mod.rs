//! Talking to a probe (or `mwd-probe-sim`): the serial port with hard deadlines,
//! the host end of the link protocol over it, and the operations `mwd-calib
//! probe …` runs through that link.

pub mod link;
pub mod ops;
pub mod serial;
