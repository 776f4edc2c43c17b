//! Reading what a stand writes: CSV tables whose errors name file, line and
//! column ([`csv`], over [`input`]'s locations), workbook sheets read as the same
//! tables ([`workbook`], errors naming `sheet!A1`), a stand's own layout
//! ([`profile`]), stand files ([`stand`]) and time-series logs with their
//! schedule of positions ([`schedule`]).

pub mod csv;
pub mod input;
pub mod profile;
pub mod schedule;
pub mod stand;
pub mod workbook;
