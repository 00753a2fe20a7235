//! Bench-only baseline: Pinocchio's C++ `crba` + `rnea` (the mass matrix and `−f` of eomgen's
//! `J q̈ = f + …` at a fixed base, gravity on) and `aba` (forward dynamics), compiled by
//! `build.rs` from `cpp/` against the headers of the `pin` PyPI wheel with `-O3 -march=native`
//! (`benches/README.md`, "Pinocchio C++"). The model is built joint by joint from eomgen's own
//! numeric tree ([`Mechanism`]: joint origins and rotations, axes, masses, centres of mass,
//! inertias), so a bench needs no URDF; `tests/agrees_with_generated.rs` checks that it computes
//! the generated code's `J` and `f`.
//!
//! Where the wheel was not found at build time, or the build was not optimized, [`Pinocchio::new`]
//! returns [`Unavailable`] with the reason, and the benches say so and skip (the build script's
//! decisions: `build_plan.rs`, tested by `tests/skip_path.rs`).

use std::fmt;

use eomgen_runtime::model::{JointType, Mechanism};

/// Why the baseline is not in this build.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Unavailable(pub String);

impl fmt::Display for Unavailable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Pinocchio C++ baseline not built: {}", self.0)
    }
}

impl std::error::Error for Unavailable {}

/// The reason `build.rs` left the C++ out (empty when it is in).
const SKIPPED: &str = include_str!(concat!(env!("OUT_DIR"), "/skipped.txt"));

/// Whether this build has the C++ (`cfg(eomgen_pinocchio)`), else why not.
pub fn available() -> Result<(), Unavailable> {
    if cfg!(eomgen_pinocchio) {
        Ok(())
    } else if SKIPPED.is_empty() {
        Err(Unavailable("no reason recorded".into()))
    } else {
        Err(Unavailable(SKIPPED.into()))
    }
}

#[cfg(eomgen_pinocchio)]
mod ffi {
    #[repr(C)]
    pub struct Handle {
        _private: [u8; 0],
    }

    unsafe extern "C" {
        pub fn eomgen_pin_new(gravity: f64) -> *mut Handle;
        pub fn eomgen_pin_free(h: *mut Handle);
        pub fn eomgen_pin_add_body(
            h: *mut Handle,
            parent: i32,
            rotation: *const f64,
            origin: *const f64,
            kind: i32,
            axis: *const f64,
            mass: f64,
            com: *const f64,
            inertia: *const f64,
        ) -> i32;
        pub fn eomgen_pin_finish(h: *mut Handle) -> i32;
        pub fn eomgen_pin_crba_rnea(h: *mut Handle, q: *const f64, v: *const f64, zero: *const f64);
        pub fn eomgen_pin_crba_world_rnea(
            h: *mut Handle,
            q: *const f64,
            v: *const f64,
            zero: *const f64,
        );
        pub fn eomgen_pin_read(h: *const Handle, mass_matrix: *mut f64, tau: *mut f64);
        pub fn eomgen_pin_aba(
            h: *mut Handle,
            q: *const f64,
            v: *const f64,
            tau: *const f64,
            ddq: *mut f64,
        );
    }
}

/// A Pinocchio model and its workspace (`pinocchio::Model`, `pinocchio::Data`), built from an
/// eomgen [`Mechanism`] with the base fixed: the joint of body `k` is Pinocchio's joint `k + 1`
/// (a body on the base hangs on Pinocchio's universe, joint 0), so the coordinates are in the
/// same order.
pub struct Pinocchio {
    #[cfg(eomgen_pinocchio)]
    handle: *mut ffi::Handle,
    dof: usize,
    zero: Vec<f64>,
}

impl fmt::Debug for Pinocchio {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Pinocchio")
            .field("dof", &self.dof)
            .finish_non_exhaustive()
    }
}

impl Pinocchio {
    /// Builds the model of `mechanism` body by body: joint placement = (`rotation` or the
    /// identity, `origin`), a revolute or prismatic joint along `axis` (Pinocchio's RX/RY/RZ,
    /// PX/PY/PZ where the axis is a unit axis of the joint frame), the body's mass, centre of
    /// mass and inertia about it in the body frame; gravity `−g ẑ` of frame 0.
    pub fn new(mechanism: &Mechanism) -> Result<Pinocchio, Unavailable> {
        available()?;
        #[cfg(eomgen_pinocchio)]
        {
            build(mechanism)
        }
        #[cfg(not(eomgen_pinocchio))]
        {
            let _ = mechanism;
            unreachable!("available() refuses builds without the C++")
        }
    }

    /// Number of coordinates.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// `crba(q)` and `rnea(q, q̇, 0)`, left in Pinocchio's workspace (read them with
    /// [`Pinocchio::read`]): the pair timed against the generated `J + f`.
    pub fn crba_rnea(&mut self, q: &[f64], qd: &[f64]) {
        assert!(q.len() == self.dof && qd.len() == self.dof);
        #[cfg(eomgen_pinocchio)]
        // SAFETY: the handle is live (freed only by drop); q, qd and zero hold dof numbers each,
        // as Pinocchio reads them (asserted above; `zero` sized at construction)
        unsafe {
            ffi::eomgen_pin_crba_rnea(self.handle, q.as_ptr(), qd.as_ptr(), self.zero.as_ptr());
        }
    }

    /// [`Pinocchio::crba_rnea`] with `crba`'s WORLD convention (composite inertias in the world
    /// frame; the default is LOCAL): the same results, by Pinocchio's other formulation.
    pub fn crba_world_rnea(&mut self, q: &[f64], qd: &[f64]) {
        assert!(q.len() == self.dof && qd.len() == self.dof);
        #[cfg(eomgen_pinocchio)]
        // SAFETY: as in `crba_rnea`
        unsafe {
            ffi::eomgen_pin_crba_world_rnea(
                self.handle,
                q.as_ptr(),
                qd.as_ptr(),
                self.zero.as_ptr(),
            );
        }
    }

    /// The last [`Pinocchio::crba_rnea`]'s (or [`Pinocchio::crba_world_rnea`]'s) results: the mass matrix, row-major `dof × dof`
    /// (symmetric, the lower triangle from the upper one `crba` fills), and rnea's torques, `−f`.
    pub fn read(&self, mass_matrix: &mut [f64], tau: &mut [f64]) {
        assert!(mass_matrix.len() == self.dof * self.dof && tau.len() == self.dof);
        #[cfg(eomgen_pinocchio)]
        // SAFETY: the handle is live; the outputs have the sizes the shim writes (asserted)
        unsafe {
            ffi::eomgen_pin_read(self.handle, mass_matrix.as_mut_ptr(), tau.as_mut_ptr());
        }
    }

    /// `aba(q, q̇, τ)`: the accelerations, into `qdd`.
    pub fn aba(&mut self, q: &[f64], qd: &[f64], tau: &[f64], qdd: &mut [f64]) {
        let n = self.dof;
        assert!(q.len() == n && qd.len() == n && tau.len() == n && qdd.len() == n);
        #[cfg(eomgen_pinocchio)]
        // SAFETY: the handle is live; every array holds dof numbers (asserted)
        unsafe {
            ffi::eomgen_pin_aba(
                self.handle,
                q.as_ptr(),
                qd.as_ptr(),
                tau.as_ptr(),
                qdd.as_mut_ptr(),
            );
        }
    }
}

#[cfg(eomgen_pinocchio)]
fn build(mechanism: &Mechanism) -> Result<Pinocchio, Unavailable> {
    // SAFETY: a fresh handle, or null (refused below)
    let handle = unsafe { ffi::eomgen_pin_new(mechanism.gravity) };
    assert!(!handle.is_null(), "Pinocchio: out of memory");
    // owns the handle from here on (freed on every path)
    let mut pin = Pinocchio {
        handle,
        dof: 0,
        zero: Vec::new(),
    };
    for (k, b) in mechanism.bodies.iter().enumerate() {
        let rotation: [f64; 9] = match &b.rotation {
            None => [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            Some(r) => std::array::from_fn(|e| r[(e / 3, e % 3)]),
        };
        let i = &b.inertia;
        let inertia = [
            i[(0, 0)],
            i[(1, 1)],
            i[(2, 2)],
            i[(0, 1)],
            i[(0, 2)],
            i[(1, 2)],
        ];
        let kind = match b.joint {
            JointType::Revolute => 0,
            JointType::Prismatic => 1,
            JointType::Fixed => unreachable!("Mechanism has fixed joints welded away"),
        };
        let parent = b.parent.map_or(0, |p| p as i32 + 1);
        // SAFETY: the handle is live; every pointer is to 3, 9 or 6 numbers as the shim reads
        let id = unsafe {
            ffi::eomgen_pin_add_body(
                pin.handle,
                parent,
                rotation.as_ptr(),
                b.origin.as_ptr(),
                kind,
                b.axis.as_ptr(),
                b.mass,
                b.com.as_ptr(),
                inertia.as_ptr(),
            )
        };
        assert_eq!(
            id,
            k as i32 + 1,
            "Pinocchio refused body {} ({})",
            k,
            b.name
        );
    }
    // SAFETY: the handle is live
    let n = unsafe { ffi::eomgen_pin_finish(pin.handle) };
    assert_eq!(
        n as usize,
        mechanism.bodies.len(),
        "one coordinate per body"
    );
    pin.dof = n as usize;
    pin.zero = vec![0.0; pin.dof];
    Ok(pin)
}

impl Drop for Pinocchio {
    fn drop(&mut self) {
        #[cfg(eomgen_pinocchio)]
        // SAFETY: the handle came from eomgen_pin_new and is freed once, here
        unsafe {
            ffi::eomgen_pin_free(self.handle);
        }
    }
}
