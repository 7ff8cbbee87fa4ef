//! IPOPT's C interface (`IpStdCInterface.h`), loaded at run time.
//!
//! The library is opened by its usual names (or the path in the
//! environment variable [`LIBRARY_VARIABLE`]) the first time a solve asks
//! for it, and stays loaded for the life of the process, so the default
//! build needs no IPOPT and a missing library is a clear error, never a
//! link failure.
//!
//! Types: `Number` is `double`, `Index` and `Int` are `int`. `Bool` is
//! `int` up to IPOPT 3.13 and C's `bool` from 3.14 on. Both are read here
//! as their low byte (what a 3.14 `bool` is, and what a 3.11 `int` of 0 or
//! 1 holds), and the callbacks return an `int` of 0 or 1 (whose low byte a
//! 3.14 caller reads).

use std::ffi::{c_char, c_int, c_void};
use std::sync::OnceLock;

pub type Number = f64;
pub type Index = c_int;
/// An opaque `IpoptProblem`.
pub type Problem = *mut c_void;
/// A `Bool` returned by the library (see the module doc).
pub type LibBool = u8;
/// A `Bool` a callback returns.
pub type CbBool = c_int;
pub type UserData = *mut c_void;

pub type EvalF =
    unsafe extern "C" fn(Index, *const Number, CbBool, *mut Number, UserData) -> CbBool;
pub type EvalGradF =
    unsafe extern "C" fn(Index, *const Number, CbBool, *mut Number, UserData) -> CbBool;
pub type EvalG =
    unsafe extern "C" fn(Index, *const Number, CbBool, Index, *mut Number, UserData) -> CbBool;
pub type EvalJacG = unsafe extern "C" fn(
    Index,
    *const Number,
    CbBool,
    Index,
    Index,
    *mut Index,
    *mut Index,
    *mut Number,
    UserData,
) -> CbBool;
pub type EvalH = unsafe extern "C" fn(
    Index,
    *const Number,
    CbBool,
    Number,
    Index,
    *const Number,
    CbBool,
    Index,
    *mut Index,
    *mut Index,
    *mut Number,
    UserData,
) -> CbBool;
pub type Intermediate = unsafe extern "C" fn(
    Index,
    Index,
    Number,
    Number,
    Number,
    Number,
    Number,
    Number,
    Number,
    Number,
    Index,
    UserData,
) -> CbBool;

type CreateFn = unsafe extern "C" fn(
    Index,
    *const Number,
    *const Number,
    Index,
    *const Number,
    *const Number,
    Index,
    Index,
    Index,
    EvalF,
    EvalG,
    EvalGradF,
    EvalJacG,
    EvalH,
) -> Problem;
type FreeFn = unsafe extern "C" fn(Problem);
type StrOptionFn = unsafe extern "C" fn(Problem, *const c_char, *const c_char) -> LibBool;
type NumOptionFn = unsafe extern "C" fn(Problem, *const c_char, Number) -> LibBool;
type IntOptionFn = unsafe extern "C" fn(Problem, *const c_char, c_int) -> LibBool;
type OutputFileFn = unsafe extern "C" fn(Problem, *const c_char, c_int) -> LibBool;
type SetIntermediateFn = unsafe extern "C" fn(Problem, Intermediate) -> LibBool;
type SolveFn = unsafe extern "C" fn(
    Problem,
    *mut Number,
    *mut Number,
    *mut Number,
    *mut Number,
    *mut Number,
    *mut Number,
    UserData,
) -> c_int;
type VersionFn = unsafe extern "C" fn(*mut c_int, *mut c_int, *mut c_int);

/// The environment variable that names the library's path, where it is
/// not found by its usual names.
pub const LIBRARY_VARIABLE: &str = "TRAJBENCH_IPOPT_LIBRARY";

/// The usual names of the shared library, newest first.
const LIBRARY_NAMES: &[&str] = &[
    "libipopt.so.3",
    "libipopt.so.1",
    "libipopt.so",
    "libipopt.3.dylib",
    "libipopt.dylib",
    "ipopt-3.dll",
    "ipopt.dll",
];

/// What a user without the library is told.
pub const INSTALL_HINT: &str = "install IPOPT's shared library: on Debian and Ubuntu `apt-get install coinor-libipopt-dev` (IPOPT 3.11 with MUMPS), elsewhere your package manager's ipopt package; or set TRAJBENCH_IPOPT_LIBRARY to the library's path";

/// The entry points of a loaded library.
pub struct Ipopt {
    pub create: CreateFn,
    pub free: FreeFn,
    pub str_option: StrOptionFn,
    pub num_option: NumOptionFn,
    pub int_option: IntOptionFn,
    pub output_file: OutputFileFn,
    pub set_intermediate: SetIntermediateFn,
    pub solve: SolveFn,
    /// `GetIpoptVersion`, from IPOPT 3.14 on.
    pub version: Option<VersionFn>,
    /// The name or path the library was opened by.
    pub opened_as: String,
    _library: libloading::Library,
}

// SAFETY: the struct holds plain function pointers into a library that is
// never unloaded; calls into it are serialized by the backend's lock.
unsafe impl Send for Ipopt {}
unsafe impl Sync for Ipopt {}

static LIBRARY: OnceLock<Result<Ipopt, String>> = OnceLock::new();

/// The library, opened on first use; `Err` says what was tried and how
/// to install it.
pub fn library() -> Result<&'static Ipopt, String> {
    LIBRARY.get_or_init(open).as_ref().map_err(Clone::clone)
}

fn open() -> Result<Ipopt, String> {
    let candidates: Vec<String> = match std::env::var_os(LIBRARY_VARIABLE) {
        Some(path) if !path.is_empty() => vec![path.to_string_lossy().into_owned()],
        _ => LIBRARY_NAMES.iter().map(|s| s.to_string()).collect(),
    };
    let mut failures = Vec::new();
    for name in &candidates {
        // SAFETY: loading runs the library's initializers; IPOPT's are
        // those of an ordinary C++ shared library.
        match unsafe { libloading::Library::new(name) } {
            Ok(lib) => return bind(lib, name),
            Err(e) => failures.push(format!("{name}: {e}")),
        }
    }
    let tried = if candidates.len() == 1 {
        format!("cannot open {}", failures.join("; "))
    } else {
        format!("no IPOPT library found (tried {})", candidates.join(", "))
    };
    Err(format!("{tried}; {INSTALL_HINT}"))
}

fn bind(lib: libloading::Library, name: &str) -> Result<Ipopt, String> {
    // SAFETY: each symbol is declared with the signature of
    // IpStdCInterface.h (see the module doc for `Bool`).
    unsafe {
        fn missing(name: &str, sym: &str, e: libloading::Error) -> String {
            format!("{name} is not an IPOPT library with the C interface: no {sym} ({e})")
        }
        macro_rules! sym {
            ($s:literal) => {
                *lib.get(concat!($s, "\0").as_bytes())
                    .map_err(|e| missing(name, $s, e))?
            };
        }
        Ok(Ipopt {
            create: sym!("CreateIpoptProblem"),
            free: sym!("FreeIpoptProblem"),
            str_option: sym!("AddIpoptStrOption"),
            num_option: sym!("AddIpoptNumOption"),
            int_option: sym!("AddIpoptIntOption"),
            output_file: sym!("OpenIpoptOutputFile"),
            set_intermediate: sym!("SetIntermediateCallback"),
            solve: sym!("IpoptSolve"),
            version: lib.get::<VersionFn>(b"GetIpoptVersion\0").ok().map(|s| *s),
            opened_as: name.to_string(),
            _library: lib,
        })
    }
}
