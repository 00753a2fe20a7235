//! A `J + f` body split by the outputs it computes: consecutive columns of `J` in clusters, `f`
//! in one, each emitted as its own function after a first one that computes what two clusters
//! read ([`Clusters::of`]). A parametric module's scalar and four-state bodies, and a long fixed
//! module's (docs/ir.md, "`J + f` in clusters": why, and why not the short fixed modules).
//!
//! The statements are the plan's, each emitted once and in the plan's order within its
//! function, so the values are bit for bit those of the body in one piece; only their placement
//! changes. A value two clusters read is computed in the first function and passed in a local
//! array; everything else lives in the one cluster that needs it, which writes its entries of
//! `J` (every entry of its columns and their mirrors, structural zeros included) or `f` before the
//! next cluster starts.

use crate::plan::{Operand, Stmt};

/// Consecutive columns of `J` go into one cluster until it holds at least this many statements
/// of its own: a column's own statements are the products carrying a unit acceleration up the
/// chain, a handful for a short tree and hundreds for a long chain's last columns.
pub const CLUSTER_STATEMENTS: usize = 256;

/// [`CLUSTER_STATEMENTS`] for a fixed module's scalar body, which is in clusters above the
/// emitter's `FIXED_SCALAR_CLUSTER_OPS` (chain_24_fixed alone). chain_24_fixed's function
/// in clusters of 128, 1024, 2048 and 4096 statements against 256, one binary, ABBA: 1.009-1.010,
/// 0.966-0.973, 1.051 and 1.004-1.005; in the bench 0.287-0.293 of Pinocchio's `crba` + `rnea`
/// with 1024 against 0.297-0.302 with 256 (benches/README.md, "chain_24_fixed's clusters").
/// Not monotonic in the size: a measured choice for this module, not a rule.
pub const FIXED_SCALAR_CLUSTER_STATEMENTS: usize = 1024;

/// Who reads a statement's values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Owner {
    Nobody,
    One(usize),
    Several,
}

impl Owner {
    fn join(self, other: Owner) -> Owner {
        match (self, other) {
            (Owner::Nobody, o) | (o, Owner::Nobody) => o,
            (Owner::One(a), Owner::One(b)) if a == b => Owner::One(a),
            _ => Owner::Several,
        }
    }
}

/// The temporaries a statement defines.
fn defined(s: &Stmt) -> [Option<usize>; 2] {
    match *s {
        Stmt::Unary { dst, .. } | Stmt::Binary { dst, .. } | Stmt::MulAdd { dst, .. } => {
            [Some(dst), None]
        }
        Stmt::SinCos { sin, cos, .. } => [Some(sin), Some(cos)],
    }
}

/// The operands a statement reads.
pub fn operands(s: &Stmt) -> impl Iterator<Item = Operand> {
    let operands: [Option<Operand>; 3] = match *s {
        Stmt::Unary { a, .. } | Stmt::SinCos { a, .. } => [Some(a), None, None],
        Stmt::Binary { a, b, .. } => [Some(a), Some(b), None],
        Stmt::MulAdd { a, b, c, .. } => [Some(a), Some(b), Some(c)],
    };
    operands.into_iter().flatten()
}

/// The temporary an operand is, if it is one.
pub fn temp_of(o: Operand) -> Option<usize> {
    match o {
        Operand::Temp(t) => Some(t),
        _ => None,
    }
}

/// The temporaries a statement reads.
fn read(s: &Stmt) -> impl Iterator<Item = usize> {
    operands(s).filter_map(temp_of)
}

/// The placement of a `J + f` body's statements.
#[derive(Clone, Debug, PartialEq)]
pub struct Clusters {
    /// Per cluster, the columns of `J` it writes (`f`'s cluster, the last, none).
    pub columns: Vec<std::ops::Range<usize>>,
    /// Per cluster, indices of the statements only it reads, in order.
    pub own: Vec<Vec<usize>>,
    /// Indices of the statements whose values several clusters read (or none), in order: the
    /// first function's.
    pub shared: Vec<usize>,
}

impl Clusters {
    /// The clusters of `stmts` (in the plan's order, temporaries numbered below `temps`) for
    /// `n` columns of `J`: `column_entries[c]` are the temporaries of column `c`'s entries and
    /// their mirrors, `bias` those of `f`'s. Consecutive columns are merged until a cluster has
    /// `statements` of its own ([`CLUSTER_STATEMENTS`], [`FIXED_SCALAR_CLUSTER_STATEMENTS`]);
    /// `f` is the last cluster.
    pub fn of(
        stmts: &[Stmt],
        n: usize,
        column_entries: &[Vec<usize>],
        bias: &[usize],
        temps: usize,
        statements: usize,
    ) -> Clusters {
        // one column per cluster first, to count each column's own statements
        let singles: Vec<std::ops::Range<usize>> = (0..n).map(|c| c..c + 1).collect();
        let own = Self::place(stmts, &singles, column_entries, bias, temps).1;
        let mut columns = Vec::new();
        let (mut start, mut size) = (0, 0);
        for c in 0..n {
            size += own[c].len();
            if size >= statements || c + 1 == n {
                columns.push(start..c + 1);
                (start, size) = (c + 1, 0);
            }
        }
        let (shared, own) = Self::place(stmts, &columns, column_entries, bias, temps);
        columns.push(n..n);
        Clusters {
            columns,
            own,
            shared,
        }
    }

    /// `(shared, own)` for the clusters `columns` of `J` and one more for `f`.
    fn place(
        stmts: &[Stmt],
        columns: &[std::ops::Range<usize>],
        column_entries: &[Vec<usize>],
        bias: &[usize],
        temps: usize,
    ) -> (Vec<usize>, Vec<Vec<usize>>) {
        let mut owner = vec![Owner::Nobody; temps];
        for (k, range) in columns.iter().enumerate() {
            for t in range.clone().flat_map(|c| &column_entries[c]) {
                owner[*t] = owner[*t].join(Owner::One(k));
            }
        }
        let f = columns.len();
        for &t in bias {
            owner[t] = owner[t].join(Owner::One(f));
        }
        // statements come after what they read: one sweep from the end settles every owner
        let mut of_stmt = vec![Owner::Nobody; stmts.len()];
        for (i, s) in stmts.iter().enumerate().rev() {
            let o = defined(s)
                .into_iter()
                .flatten()
                .fold(Owner::Nobody, |o, t| o.join(owner[t]));
            of_stmt[i] = o;
            for t in read(s) {
                owner[t] = owner[t].join(o);
            }
        }
        let mut own = vec![Vec::new(); f + 1];
        let mut shared = Vec::new();
        for (i, o) in of_stmt.into_iter().enumerate() {
            match o {
                Owner::One(k) => own[k].push(i),
                Owner::Several | Owner::Nobody => shared.push(i),
            }
        }
        (shared, own)
    }

    /// The temporaries defined by the shared statements, or `given` (defined before `stmts`,
    /// in the first function: the grouped sines and cosines), that a cluster reads, in the order
    /// of their definition: the slots of the array passed between the functions.
    pub fn slots(
        &self,
        stmts: &[Stmt],
        given: &[usize],
        column_entries: &[Vec<usize>],
        bias: &[usize],
        temps: usize,
    ) -> Vec<usize> {
        let mut outside = vec![false; temps];
        for &t in given {
            outside[t] = true;
        }
        for &i in &self.shared {
            for t in defined(&stmts[i]).into_iter().flatten() {
                outside[t] = true;
            }
        }
        let mut wanted = vec![false; temps];
        for own in &self.own {
            for &i in own {
                for t in read(&stmts[i]) {
                    wanted[t] |= outside[t];
                }
            }
        }
        for t in column_entries.iter().flatten().chain(bias) {
            wanted[*t] |= outside[*t];
        }
        let order = given.iter().copied().chain(
            self.shared
                .iter()
                .flat_map(|&i| defined(&stmts[i]).into_iter().flatten()),
        );
        order.filter(|&t| wanted[t]).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::BinaryOp;

    fn mul(dst: usize, a: Operand, b: Operand) -> Stmt {
        Stmt::Binary {
            dst,
            op: BinaryOp::Mul,
            a,
            b,
        }
    }

    const X: Operand = Operand::Input { input: 0, index: 0 };

    /// Column 0's entries are t2 = t1 x and t5 = t2 t4, column 1's t3 = t1 t1, `f`'s t4 = 2 x;
    /// t1 = x x feeds both columns, t4 column 0 (through t5) and `f`.
    fn example() -> (Vec<Stmt>, Vec<Vec<usize>>, Vec<usize>) {
        let t = Operand::Temp;
        let stmts = vec![
            mul(1, X, X),
            mul(2, t(1), X),
            mul(3, t(1), t(1)),
            mul(4, X, Operand::Const(2.0)),
            mul(5, t(2), t(4)),
        ];
        (stmts, vec![vec![2, 5], vec![3]], vec![4])
    }

    #[test]
    fn a_value_two_clusters_read_is_shared_and_the_rest_is_their_own() {
        let (stmts, columns, bias) = example();
        let singles = [0..1, 1..2];
        let (shared, own) = Clusters::place(&stmts, &singles, &columns, &bias, 6);
        // t1: both columns; t4: f and column 0 (through t5)
        assert_eq!(shared, vec![0, 3]);
        assert_eq!(own, vec![vec![1, 4], vec![2], vec![]]);
    }

    #[test]
    fn small_columns_merge_into_one_cluster_and_the_slots_are_what_clusters_read() {
        let (stmts, columns, bias) = example();
        let c = Clusters::of(&stmts, 2, &columns, &bias, 6, CLUSTER_STATEMENTS);
        // two columns of one statement each: far below CLUSTER_STATEMENTS, one cluster
        assert_eq!(c.columns, vec![0..2, 2..2]);
        assert_eq!(c.shared, vec![3]);
        assert_eq!(c.own, vec![vec![0, 1, 2, 4], vec![]]);
        // t4 is computed first and read by the column cluster (t5) and by `f` (its entry);
        // a given temporary (a grouped sine, 0 here) is a slot only if read
        assert_eq!(c.slots(&stmts, &[0], &columns, &bias, 6), vec![4]);
    }
}
