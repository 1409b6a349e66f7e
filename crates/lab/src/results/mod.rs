//! Result folders: every file supertwist writes, in the layout docs/spec.md §7 gives, and
//! read back where a later command needs it (`report`, `--resume`, `merge`).

pub mod compare;
pub mod folder;
pub mod run;
pub mod study;
pub mod tune;
pub mod verify;
