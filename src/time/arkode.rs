//! SUNDIALS ARKODE (ARKStep) adaptive additive Runge–Kutta IMEX for the
//! heat system
//! ```text
//! C Ṫ = f_E(t, T) + f_I(t, T),   f_E = Q (plastic heating, explicit),
//!                                 f_I = −K T + b (conduction, implicit)
//! ```
//! with C as ARKODE's (time-independent) mass matrix. ARKStep's default
//! IMEX pair is ARK4(3)7L[2]SA (Kennedy & Carpenter 2019): 4th order,
//! embedded 3rd order for the error estimate, L-stable implicit part, so the
//! stiff conduction modes (λ ~ k/(ρc_p ℓ²)) do not limit the step; steps
//! adapt to keep the weighted local error below `rtol |T| + atol`.
//!
//! f_I is linear in T with the constant Jacobian −K, so ARKODE is told the
//! problem is linearly implicit (`ARKStepSetLinear`): each stage is one
//! linear solve with C + γK (γ = h·a_ii). Both that system and the mass
//! solves with C go to [`FaerCholesky`], a direct `SUNLinearSolver`
//! implemented here on faer's sparse Cholesky: the symbolic analysis is
//! done once (C and K share one pattern, so C + γK keeps it), the numeric
//! factorisation again only when ARKODE calls `setup` (γ changed by more
//! than its threshold). Nothing dense is ever formed.
//!
//! sundials-sys generates no ARKODE bindings, so the ARKStep functions used
//! are declared below, checked against `arkode/arkode_arkstep.h` of
//! SUNDIALS 7.1 (the `ARKStep*` names exist in 6.x and 7.x alike).
//! Callbacks never unwind into C: a panic is caught and reported as an
//! unrecoverable error.

#![allow(unsafe_code)]

use std::ffi::{c_char, c_int, c_long, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use sundials_sys as sun;

use crate::physics::heat::HeatSystem;
use crate::solver::cholesky::SparseCholesky;

type RhsFn = Option<unsafe extern "C" fn(f64, sun::N_Vector, sun::N_Vector, *mut c_void) -> c_int>;
type JacFn = Option<
    unsafe extern "C" fn(
        f64,
        sun::N_Vector,
        sun::N_Vector,
        sun::SUNMatrix,
        *mut c_void,
        sun::N_Vector,
        sun::N_Vector,
        sun::N_Vector,
    ) -> c_int,
>;
type MassFn = Option<
    unsafe extern "C" fn(
        f64,
        sun::SUNMatrix,
        *mut c_void,
        sun::N_Vector,
        sun::N_Vector,
        sun::N_Vector,
    ) -> c_int,
>;

const ARK_NORMAL: c_int = 1;

extern "C" {
    fn ARKStepCreate(
        fe: RhsFn,
        fi: RhsFn,
        t0: f64,
        y0: sun::N_Vector,
        ctx: sun::SUNContext,
    ) -> *mut c_void;
    fn ARKStepSStolerances(mem: *mut c_void, rtol: f64, atol: f64) -> c_int;
    fn ARKStepSetUserData(mem: *mut c_void, data: *mut c_void) -> c_int;
    fn ARKStepSetLinearSolver(
        mem: *mut c_void,
        ls: sun::SUNLinearSolver,
        a: sun::SUNMatrix,
    ) -> c_int;
    fn ARKStepSetMassLinearSolver(
        mem: *mut c_void,
        ls: sun::SUNLinearSolver,
        m: sun::SUNMatrix,
        time_dep: c_int,
    ) -> c_int;
    fn ARKStepSetJacFn(mem: *mut c_void, jac: JacFn) -> c_int;
    fn ARKStepSetMassFn(mem: *mut c_void, mass: MassFn) -> c_int;
    fn ARKStepSetLinear(mem: *mut c_void, timedepend: c_int) -> c_int;
    fn ARKStepSetMaxNumSteps(mem: *mut c_void, mxsteps: c_long) -> c_int;
    fn ARKStepSetStopTime(mem: *mut c_void, tstop: f64) -> c_int;
    fn ARKStepSetInitStep(mem: *mut c_void, hin: f64) -> c_int;
    fn ARKStepEvolve(
        mem: *mut c_void,
        tout: f64,
        yout: sun::N_Vector,
        tret: *mut f64,
        itask: c_int,
    ) -> c_int;
    fn ARKStepGetNumSteps(mem: *mut c_void, n: *mut c_long) -> c_int;
    fn ARKStepGetNumStepAttempts(mem: *mut c_void, n: *mut c_long) -> c_int;
    fn ARKStepGetNumErrTestFails(mem: *mut c_void, n: *mut c_long) -> c_int;
    fn ARKStepGetNumRhsEvals(mem: *mut c_void, nfe: *mut c_long, nfi: *mut c_long) -> c_int;
    fn ARKStepGetNumLinSolvSetups(mem: *mut c_void, n: *mut c_long) -> c_int;
    fn ARKStepGetNumMassSolves(mem: *mut c_void, n: *mut c_long) -> c_int;
    fn ARKStepGetNumNonlinSolvIters(mem: *mut c_void, n: *mut c_long) -> c_int;
    fn ARKStepGetLastStep(mem: *mut c_void, h: *mut f64) -> c_int;
    fn ARKStepGetReturnFlagName(flag: c_long) -> *mut c_char;
    fn ARKStepFree(mem: *mut *mut c_void);
}

/// Integrator settings (typed settings of the model).
pub use crate::model::ImexSettings;

/// ARKODE's counters, cumulative since creation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ImexStats {
    /// Accepted steps.
    pub steps: u64,
    /// Step attempts (accepted + rejected).
    pub attempts: u64,
    /// Steps rejected by the error test.
    pub error_test_failures: u64,
    /// Explicit right-hand side (plastic heating) evaluations.
    pub rhs_explicit: u64,
    /// Implicit right-hand side (conduction) evaluations.
    pub rhs_implicit: u64,
    /// Numeric factorisations of C + γK (linear solver set-ups).
    pub factorisations: u64,
    /// Linear solves with C + γK.
    pub linear_solves: u64,
    /// Mass solves with C.
    pub mass_solves: u64,
    /// Newton iterations (one per implicit stage: the system is linear).
    pub newton_iterations: u64,
}

/// ARKODE failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "ARKODE failed in {call} at t = {time:.6e} s: {name} ({flag}){}",
    colon_message(message)
)]
pub struct ArkodeError {
    /// What was being done ("ARKStepEvolve", "ARKStepCreate", …).
    pub call: &'static str,
    /// ARKODE's return flag.
    pub flag: i32,
    /// ARKODE's name for the flag (e.g. "ARK_TOO_MUCH_WORK").
    pub name: String,
    /// ARKODE's own message, when it gave one.
    pub message: String,
    /// Time reached [s].
    pub time: f64,
}

/// ": MESSAGE" (trimmed) when ARKODE gave one, else nothing.
fn colon_message(message: &str) -> String {
    if message.is_empty() {
        String::new()
    } else {
        format!(": {}", message.trim())
    }
}

/// What the callbacks see (ARKODE's user data).
struct Callbacks {
    system: HeatSystem,
    /// Explicit source Q [W per unit thickness], constant over an advance.
    source: Vec<f64>,
    /// −K on the shared pattern (the Jacobian of f_I).
    minus_k: Vec<f64>,
    /// The last message of ARKODE's error handler.
    message: String,
}

/// A direct `SUNLinearSolver` on faer's sparse Cholesky.
struct FaerCholesky {
    what: &'static str,
    matrix: Option<SparseColMat<usize, f64>>,
    factor: Option<SparseCholesky>,
    last_flag: i64,
    setups: u64,
    solves: u64,
}

/// Views a CSC `SUNSparseMatrix` as (n, col_ptr, row_idx, values).
///
/// # Safety
/// `a` must be a valid CSC sparse SUNMatrix.
unsafe fn sparse_parts<'a>(a: sun::SUNMatrix) -> (usize, &'a [i64], &'a [i64], &'a mut [f64]) {
    let c = (*a).content as *mut sun::_SUNMatrixContent_Sparse;
    let n = (*c).N as usize;
    let ptr = std::slice::from_raw_parts((*c).indexptrs, n + 1);
    // nnz is the last column pointer, not NNZ (which is the capacity).
    let nnz = ptr[n] as usize;
    let idx = std::slice::from_raw_parts((*c).indexvals, nnz);
    let val = std::slice::from_raw_parts_mut((*c).data, nnz);
    (n, ptr, idx, val)
}

/// Writes a faer CSC matrix (pattern and values) into a SUNSparseMatrix
/// whose capacity is at least its nnz.
///
/// # Safety
/// `dst` must be a valid CSC sparse SUNMatrix of the same order.
unsafe fn write_sparse(dst: sun::SUNMatrix, col_ptr: &[usize], row_idx: &[usize], values: &[f64]) {
    let c = (*dst).content as *mut sun::_SUNMatrixContent_Sparse;
    let n = (*c).N as usize;
    let ptr = std::slice::from_raw_parts_mut((*c).indexptrs, n + 1);
    for (d, &s) in ptr.iter_mut().zip(col_ptr) {
        *d = s as i64;
    }
    let nnz = values.len();
    let idx = std::slice::from_raw_parts_mut((*c).indexvals, nnz);
    for (d, &s) in idx.iter_mut().zip(row_idx) {
        *d = s as i64;
    }
    std::slice::from_raw_parts_mut((*c).data, nnz).copy_from_slice(values);
}

unsafe fn ls_content<'a>(s: sun::SUNLinearSolver) -> &'a mut FaerCholesky {
    &mut *((*s).content as *mut FaerCholesky)
}

unsafe extern "C" fn ls_gettype(_s: sun::SUNLinearSolver) -> sun::SUNLinearSolver_Type {
    sun::SUNLinearSolver_Type_SUNLINEARSOLVER_DIRECT
}

/// Recoverable failure (ARKODE cuts the step): SUNLS_PACKAGE_FAIL_REC.
const LS_RECOVERABLE: c_int = sun::SUNLS_PACKAGE_FAIL_REC as c_int;
/// Unrecoverable failure.
const LS_FATAL: c_int = -1;

unsafe extern "C" fn ls_setup(s: sun::SUNLinearSolver, a: sun::SUNMatrix) -> c_int {
    let r = catch_unwind(AssertUnwindSafe(|| {
        let ls = ls_content(s);
        let (n, ptr, idx, val) = sparse_parts(a);
        let same = ls.matrix.as_ref().is_some_and(|m| {
            m.nrows() == n
                && m.symbolic()
                    .col_ptr()
                    .iter()
                    .zip(ptr)
                    .all(|(&x, &y)| x as i64 == y)
                && m.symbolic().row_idx().len() == idx.len()
                && m.symbolic()
                    .row_idx()
                    .iter()
                    .zip(idx)
                    .all(|(&x, &y)| x as i64 == y)
        });
        ls.setups += 1;
        if same {
            let m = ls.matrix.as_mut().unwrap_or_else(|| unreachable!());
            m.val_mut().copy_from_slice(val);
            let f = ls.factor.as_mut().unwrap_or_else(|| unreachable!());
            match f.refactor(m) {
                Ok(()) => 0,
                Err(_) => LS_RECOVERABLE,
            }
        } else {
            let cp: Vec<usize> = ptr.iter().map(|&x| x as usize).collect();
            let ri: Vec<usize> = idx.iter().map(|&x| x as usize).collect();
            let sym = SymbolicSparseColMat::new_checked(n, n, cp, None, ri);
            let m = SparseColMat::new(sym, val.to_vec());
            match SparseCholesky::new(&m, 1, ls.what) {
                Ok(f) => {
                    ls.factor = Some(f);
                    ls.matrix = Some(m);
                    0
                }
                Err(_) => LS_RECOVERABLE,
            }
        }
    }));
    let flag = r.unwrap_or(LS_FATAL);
    ls_content(s).last_flag = flag as i64;
    flag
}

unsafe extern "C" fn ls_solve(
    s: sun::SUNLinearSolver,
    _a: sun::SUNMatrix,
    x: sun::N_Vector,
    b: sun::N_Vector,
    _tol: f64,
) -> c_int {
    let r = catch_unwind(AssertUnwindSafe(|| {
        let ls = ls_content(s);
        let Some(f) = ls.factor.as_mut() else {
            return LS_FATAL;
        };
        let n = f.n();
        let xs = std::slice::from_raw_parts_mut(sun::N_VGetArrayPointer(x), n);
        let bs = std::slice::from_raw_parts(sun::N_VGetArrayPointer(b), n);
        xs.copy_from_slice(bs);
        f.solve_in_place(xs);
        ls.solves += 1;
        if xs.iter().all(|v| v.is_finite()) {
            0
        } else {
            LS_RECOVERABLE
        }
    }));
    let flag = r.unwrap_or(LS_FATAL);
    ls_content(s).last_flag = flag as i64;
    flag
}

unsafe extern "C" fn ls_lastflag(s: sun::SUNLinearSolver) -> sun::sunindextype {
    ls_content(s).last_flag
}

unsafe extern "C" fn ls_free(s: sun::SUNLinearSolver) -> sun::SUNErrCode {
    if s.is_null() {
        return 0;
    }
    if !(*s).content.is_null() {
        drop(Box::from_raw((*s).content as *mut FaerCholesky));
        (*s).content = std::ptr::null_mut();
    }
    sun::SUNLinSolFreeEmpty(s);
    0
}

unsafe fn new_linear_solver(
    ctx: sun::SUNContext,
    what: &'static str,
) -> Option<sun::SUNLinearSolver> {
    let s = sun::SUNLinSolNewEmpty(ctx);
    if s.is_null() {
        return None;
    }
    let content = Box::new(FaerCholesky {
        what,
        matrix: None,
        factor: None,
        last_flag: 0,
        setups: 0,
        solves: 0,
    });
    (*s).content = Box::into_raw(content) as *mut c_void;
    let ops = &mut *(*s).ops;
    ops.gettype = Some(ls_gettype);
    ops.setup = Some(ls_setup);
    ops.solve = Some(ls_solve);
    ops.lastflag = Some(ls_lastflag);
    ops.free = Some(ls_free);
    Some(s)
}

unsafe fn user<'a>(data: *mut c_void) -> &'a mut Callbacks {
    &mut *(data as *mut Callbacks)
}

unsafe extern "C" fn rhs_explicit(
    _t: f64,
    _y: sun::N_Vector,
    ydot: sun::N_Vector,
    data: *mut c_void,
) -> c_int {
    catch_unwind(AssertUnwindSafe(|| {
        let cb = user(data);
        let n = cb.source.len();
        std::slice::from_raw_parts_mut(sun::N_VGetArrayPointer(ydot), n)
            .copy_from_slice(&cb.source);
        0
    }))
    .unwrap_or(-1)
}

unsafe extern "C" fn rhs_implicit(
    _t: f64,
    y: sun::N_Vector,
    ydot: sun::N_Vector,
    data: *mut c_void,
) -> c_int {
    catch_unwind(AssertUnwindSafe(|| {
        let cb = user(data);
        let n = cb.system.n();
        let ys = std::slice::from_raw_parts(sun::N_VGetArrayPointer(y), n);
        let out = std::slice::from_raw_parts_mut(sun::N_VGetArrayPointer(ydot), n);
        cb.system.implicit_rhs(ys, out);
        if out.iter().all(|v| v.is_finite()) {
            0
        } else {
            1 // recoverable: ARKODE retries with a smaller step
        }
    }))
    .unwrap_or(-1)
}

#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn jacobian(
    _t: f64,
    _y: sun::N_Vector,
    _fy: sun::N_Vector,
    jac: sun::SUNMatrix,
    data: *mut c_void,
    _t1: sun::N_Vector,
    _t2: sun::N_Vector,
    _t3: sun::N_Vector,
) -> c_int {
    catch_unwind(AssertUnwindSafe(|| {
        let cb = user(data);
        let k = cb.system.conductivity.symbolic();
        write_sparse(jac, k.col_ptr(), k.row_idx(), &cb.minus_k);
        0
    }))
    .unwrap_or(-1)
}

unsafe extern "C" fn mass(
    _t: f64,
    m: sun::SUNMatrix,
    data: *mut c_void,
    _t1: sun::N_Vector,
    _t2: sun::N_Vector,
    _t3: sun::N_Vector,
) -> c_int {
    catch_unwind(AssertUnwindSafe(|| {
        let cb = user(data);
        let c = &cb.system.capacity;
        write_sparse(m, c.symbolic().col_ptr(), c.symbolic().row_idx(), c.val());
        0
    }))
    .unwrap_or(-1)
}

unsafe extern "C" fn error_handler(
    _line: c_int,
    func: *const c_char,
    _file: *const c_char,
    msg: *const c_char,
    _code: sun::SUNErrCode,
    data: *mut c_void,
    _ctx: sun::SUNContext,
) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let cb = user(data);
        let text = |p: *const c_char| {
            if p.is_null() {
                String::new()
            } else {
                CStr::from_ptr(p).to_string_lossy().into_owned()
            }
        };
        cb.message = format!("{}: {}", text(func), text(msg));
    }));
}

/// The ARKStep integrator of one heat system. Owns every SUNDIALS object
/// it creates and frees them on drop.
pub struct Imex {
    ctx: sun::SUNContext,
    mem: *mut c_void,
    y: sun::N_Vector,
    a: sun::SUNMatrix,
    m: sun::SUNMatrix,
    ls: sun::SUNLinearSolver,
    mls: sun::SUNLinearSolver,
    callbacks: Box<Callbacks>,
    time: f64,
    settings: ImexSettings,
    /// Counters of the integrators this one continues (see [`Imex::restarted`]).
    base: ImexStats,
    /// The first step it was given (0: ARKODE's estimate).
    first_step: f64,
}

/// What a checkpoint keeps of an integrator: T_I at its time, the step to
/// start with, and the counters so far. ARKODE's internal history (the
/// error controller's past estimates) is not exposed, so a checkpoint
/// restarts the integrator there, in the run that writes it as in the run
/// that resumes from it ([`Imex::restarted`]).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ImexCheckpoint {
    /// Time [s].
    pub time: f64,
    /// T_I.
    pub temperature: Vec<f64>,
    /// First step of the restarted integrator [s] (0: ARKODE's estimate).
    pub first_step: f64,
    /// Counters so far.
    pub stats: ImexStats,
}

// The raw pointers are owned by this struct alone and only touched through
// &mut self.
unsafe impl Send for Imex {}
unsafe impl Sync for Imex {}

impl std::fmt::Debug for Imex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Imex(n = {}, t = {:.6e}, {:?})",
            self.callbacks.system.n(),
            self.time,
            self.settings
        )
    }
}

fn flag_name(flag: c_int) -> String {
    // SAFETY: ARKStepGetReturnFlagName returns a malloc'ed C string (or null).
    unsafe {
        let p = ARKStepGetReturnFlagName(flag as c_long);
        if p.is_null() {
            return format!("flag {flag}");
        }
        let s = CStr::from_ptr(p).to_string_lossy().into_owned();
        libc_free(p as *mut c_void);
        s
    }
}

extern "C" {
    #[link_name = "free"]
    fn libc_free(p: *mut c_void);
}

impl Imex {
    /// Sets up ARKStep for `system` from T(t0) = `t_init`.
    pub fn new(
        system: HeatSystem,
        t0: f64,
        t_init: &[f64],
        settings: ImexSettings,
    ) -> Result<Self, ArkodeError> {
        Self::continuing(system, t0, t_init, settings, 0.0, ImexStats::default())
    }

    /// A fresh integrator that continues this one from its current time
    /// and T_I, starting with the last step taken, its counters carried on.
    /// Used at every checkpoint of a run, so that the run that writes the
    /// checkpoint and the run that resumes from it continue alike: both
    /// start an integrator at the same time from the same T_I and step
    /// ([`Imex::from_checkpoint`]).
    pub fn restarted(&self) -> Result<Self, ArkodeError> {
        let c = self.checkpoint();
        Self::from_checkpoint(self.callbacks.system.clone(), self.settings, &c)
    }

    /// What a checkpoint keeps of this integrator.
    pub fn checkpoint(&self) -> ImexCheckpoint {
        ImexCheckpoint {
            time: self.time,
            temperature: self.temperature().to_vec(),
            // Before its first step, the step it was given.
            first_step: match self.last_step() {
                h if h > 0.0 => h,
                _ => self.first_step,
            },
            stats: self.stats(),
        }
    }

    /// The integrator a checkpoint continues (see [`Imex::restarted`]).
    pub fn from_checkpoint(
        system: HeatSystem,
        settings: ImexSettings,
        c: &ImexCheckpoint,
    ) -> Result<Self, ArkodeError> {
        Self::continuing(
            system,
            c.time,
            &c.temperature,
            settings,
            c.first_step,
            c.stats,
        )
    }

    /// The settings.
    pub fn settings(&self) -> ImexSettings {
        self.settings
    }

    fn continuing(
        system: HeatSystem,
        t0: f64,
        t_init: &[f64],
        settings: ImexSettings,
        first_step: f64,
        base: ImexStats,
    ) -> Result<Self, ArkodeError> {
        if t_init.len() != system.n() {
            return Err(ArkodeError {
                call: "setting up the heat integrator",
                flag: -1,
                name: "size mismatch".into(),
                message: format!("{} temperatures for {} unknowns", t_init.len(), system.n()),
                time: t0,
            });
        }
        let n = system.n();
        let nnz = system.conductivity.val().len();
        let minus_k = system.conductivity.val().iter().map(|v| -v).collect();
        let mut callbacks = Box::new(Callbacks {
            system,
            source: vec![0.0; n],
            minus_k,
            message: String::new(),
        });
        let fail = |call: &'static str, flag: c_int, message: String| ArkodeError {
            call,
            flag,
            name: flag_name(flag),
            message,
            time: t0,
        };
        // SAFETY: every object is created here, checked for null, and owned
        // by the returned struct (freed in Drop, also on the error paths
        // through `cleanup`).
        unsafe {
            let mut ctx: sun::SUNContext = std::ptr::null_mut();
            if sun::SUNContext_Create(sun::comm_no_mpi(), &mut ctx) != 0 || ctx.is_null() {
                return Err(fail("SUNContext_Create", -1, String::new()));
            }
            // ARKODE's messages come to us (no printing to stderr).
            sun::SUNContext_ClearErrHandlers(ctx);
            let data = callbacks.as_mut() as *mut Callbacks as *mut c_void;
            sun::SUNContext_PushErrHandler(ctx, Some(error_handler), data);
            let y = sun::N_VNew_Serial(n as sun::sunindextype, ctx);
            let a = sun::SUNSparseMatrix(
                n as sun::sunindextype,
                n as sun::sunindextype,
                nnz as sun::sunindextype,
                sun::CSC_MAT as c_int,
                ctx,
            );
            let m = sun::SUNSparseMatrix(
                n as sun::sunindextype,
                n as sun::sunindextype,
                nnz as sun::sunindextype,
                sun::CSC_MAT as c_int,
                ctx,
            );
            let ls = new_linear_solver(ctx, "implicit heat system C + γK");
            let mls = new_linear_solver(ctx, "heat capacity");
            let mut s = Imex {
                ctx,
                mem: std::ptr::null_mut(),
                y,
                a,
                m,
                ls: ls.unwrap_or(std::ptr::null_mut()),
                mls: mls.unwrap_or(std::ptr::null_mut()),
                callbacks,
                time: t0,
                settings,
                base,
                first_step,
            };
            if s.y.is_null() || s.a.is_null() || s.m.is_null() || s.ls.is_null() || s.mls.is_null()
            {
                return Err(fail(
                    "creating SUNDIALS objects",
                    -1,
                    "out of memory".into(),
                ));
            }
            std::slice::from_raw_parts_mut(sun::N_VGetArrayPointer(s.y), n).copy_from_slice(t_init);
            s.mem = ARKStepCreate(Some(rhs_explicit), Some(rhs_implicit), t0, s.y, ctx);
            if s.mem.is_null() {
                let msg = s.callbacks.message.clone();
                return Err(fail("ARKStepCreate", -1, msg));
            }
            let data = s.callbacks.as_mut() as *mut Callbacks as *mut c_void;
            let calls: [(&'static str, c_int); 10] = [
                ("ARKStepSetUserData", ARKStepSetUserData(s.mem, data)),
                (
                    "ARKStepSStolerances",
                    ARKStepSStolerances(s.mem, settings.rtol, settings.atol),
                ),
                (
                    "ARKStepSetLinearSolver",
                    ARKStepSetLinearSolver(s.mem, s.ls, s.a),
                ),
                ("ARKStepSetJacFn", ARKStepSetJacFn(s.mem, Some(jacobian))),
                (
                    "ARKStepSetMassLinearSolver",
                    ARKStepSetMassLinearSolver(s.mem, s.mls, s.m, 0),
                ),
                ("ARKStepSetMassFn", ARKStepSetMassFn(s.mem, Some(mass))),
                ("ARKStepSetLinear", ARKStepSetLinear(s.mem, 0)),
                (
                    "ARKStepSetMaxNumSteps",
                    ARKStepSetMaxNumSteps(s.mem, settings.max_steps as c_long),
                ),
                (
                    "ARKStepSetInitStep",
                    if first_step > 0.0 {
                        ARKStepSetInitStep(s.mem, first_step)
                    } else {
                        0
                    },
                ),
                ("(none)", 0),
            ];
            for (call, flag) in calls {
                if flag != 0 {
                    let msg = s.callbacks.message.clone();
                    return Err(fail(call, flag, msg));
                }
            }
            Ok(s)
        }
    }

    /// The heat system.
    pub fn system(&self) -> &HeatSystem {
        &self.callbacks.system
    }

    /// Current time [s].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The current temperature coefficients T_I.
    pub fn temperature(&self) -> &[f64] {
        // SAFETY: y is a serial N_Vector of length n owned by self.
        unsafe {
            std::slice::from_raw_parts(sun::N_VGetArrayPointer(self.y), self.callbacks.system.n())
        }
    }

    /// Advances to `t_end` with the explicit source Q = `source` held
    /// constant (the plastic heating of the coupling interval). ARKODE stops
    /// exactly at `t_end` (a stop time), so a change of source between two
    /// calls is a clean restart of the right-hand side, never interpolated.
    pub fn advance(&mut self, t_end: f64, source: &[f64]) -> Result<(), ArkodeError> {
        if t_end <= self.time {
            return Ok(());
        }
        self.callbacks.source.copy_from_slice(source);
        self.callbacks.message.clear();
        let mut tret = self.time;
        // SAFETY: mem and y are valid for the lifetime of self.
        let flag = unsafe {
            ARKStepSetStopTime(self.mem, t_end);
            ARKStepEvolve(self.mem, t_end, self.y, &mut tret, ARK_NORMAL)
        };
        if flag < 0 {
            let e = ArkodeError {
                call: "ARKStepEvolve",
                flag,
                name: flag_name(flag),
                message: self.callbacks.message.clone(),
                time: tret,
            };
            self.time = tret;
            return Err(e);
        }
        self.time = t_end;
        Ok(())
    }

    /// Size of the last step taken [s].
    pub fn last_step(&self) -> f64 {
        let mut h = 0.0;
        // SAFETY: mem is valid.
        unsafe {
            ARKStepGetLastStep(self.mem, &mut h);
        }
        h
    }

    /// Cumulative counters.
    pub fn stats(&self) -> ImexStats {
        let mut v = [0 as c_long; 9];
        // SAFETY: mem is valid; each call writes one counter.
        unsafe {
            ARKStepGetNumSteps(self.mem, &mut v[0]);
            ARKStepGetNumStepAttempts(self.mem, &mut v[1]);
            ARKStepGetNumErrTestFails(self.mem, &mut v[2]);
            ARKStepGetNumRhsEvals(self.mem, &mut v[3], &mut v[4]);
            ARKStepGetNumLinSolvSetups(self.mem, &mut v[5]);
            ARKStepGetNumMassSolves(self.mem, &mut v[6]);
            ARKStepGetNumNonlinSolvIters(self.mem, &mut v[7]);
        }
        // SAFETY: ls and mls are our solvers.
        let (factorisations, linear_solves) = unsafe {
            let c = ls_content(self.ls);
            (c.setups, c.solves)
        };
        let b = self.base;
        ImexStats {
            steps: b.steps + v[0] as u64,
            attempts: b.attempts + v[1] as u64,
            error_test_failures: b.error_test_failures + v[2] as u64,
            rhs_explicit: b.rhs_explicit + v[3] as u64,
            rhs_implicit: b.rhs_implicit + v[4] as u64,
            factorisations: b.factorisations + factorisations,
            linear_solves: b.linear_solves + linear_solves,
            mass_solves: b.mass_solves + v[6] as u64,
            newton_iterations: b.newton_iterations + v[7] as u64,
        }
    }
}

impl Drop for Imex {
    fn drop(&mut self) {
        // SAFETY: each pointer is either null or owned by self, freed once.
        unsafe {
            if !self.mem.is_null() {
                ARKStepFree(&mut self.mem);
            }
            if !self.ls.is_null() {
                sun::SUNLinSolFree(self.ls);
            }
            if !self.mls.is_null() {
                sun::SUNLinSolFree(self.mls);
            }
            if !self.a.is_null() {
                sun::SUNMatDestroy(self.a);
            }
            if !self.m.is_null() {
                sun::SUNMatDestroy(self.m);
            }
            if !self.y.is_null() {
                sun::N_VDestroy(self.y);
            }
            if !self.ctx.is_null() {
                sun::SUNContext_Free(&mut self.ctx);
            }
        }
    }
}

#[cfg(test)]
mod message_tests {
    use super::ArkodeError;

    /// The message form users read: the call, the time, ARKODE's flag name
    /// and number, then its own message when it gave one (trimmed).
    #[test]
    fn arkode_error_reads_call_time_flag_and_message() {
        let mut e = ArkodeError {
            call: "ARKStepEvolve",
            flag: -1,
            name: "ARK_TOO_MUCH_WORK".into(),
            message: String::new(),
            time: 1.5e-6,
        };
        assert_eq!(
            e.to_string(),
            "ARKODE failed in ARKStepEvolve at t = 1.500000e-6 s: ARK_TOO_MUCH_WORK (-1)"
        );
        e.message = "  at t = 1.5e-6, mxstep steps taken \n".into();
        assert_eq!(
            e.to_string(),
            "ARKODE failed in ARKStepEvolve at t = 1.500000e-6 s: ARK_TOO_MUCH_WORK (-1): at t = 1.5e-6, mxstep steps taken"
        );
    }
}
