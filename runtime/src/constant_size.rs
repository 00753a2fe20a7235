//! The size dispatch of the small dense solves (`forward_dynamics.rs`, `drivetrain/linear_solve.rs`).

/// Calls `$body(n)` with `n` a constant for the sizes up to 8, so that the compiler unrolls the
/// loops of the small systems the simulator solves at every right-hand side (the gimbal's 4):
/// the same operations in the same order, hence the same bits, without loop and bounds-check
/// overhead. Larger `n` run the general loops.
macro_rules! with_constant_size {
    ($n:expr, $body:expr) => {
        match $n {
            1 => $body(1),
            2 => $body(2),
            3 => $body(3),
            4 => $body(4),
            5 => $body(5),
            6 => $body(6),
            7 => $body(7),
            8 => $body(8),
            n => $body(n),
        }
    };
}

pub(crate) use with_constant_size;
