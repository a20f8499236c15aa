//! What a run writes and reads: the run folder and its progress ([`run_dir`]), checkpoints and replay
//! buffers ([`checkpoint`]), and the one CSV format ([`csv`]).

pub mod checkpoint;
pub mod csv;
pub mod run_dir;
