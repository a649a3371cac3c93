//! Version handshake: the library version and ABI version at run time, and the constants the
//! header turns into `PHYSIINTER_VERSION_*` / `PHYSIINTER_ABI_VERSION` macros.

use std::ffi::c_char;

use super::boundary::guard_value;

/// Major version of the library the header was generated from.
pub const PHYSIINTER_VERSION_MAJOR: u32 = 0;
/// Minor version of the library the header was generated from.
pub const PHYSIINTER_VERSION_MINOR: u32 = 1;
/// Patch version of the library the header was generated from.
pub const PHYSIINTER_VERSION_PATCH: u32 = 0;
/// ABI version of the header: bumped on any incompatible change to a function signature,
/// struct layout or status code meaning. A host should check
/// `physiinter_abi_version() == PHYSIINTER_ABI_VERSION` at start-up.
pub const PHYSIINTER_ABI_VERSION: u32 = 1;

static VERSION_CSTR: &str = concat!(env!("CARGO_PKG_VERSION"), "\0");

/// The library version as a static NUL-terminated string `"MAJOR.MINOR.PATCH"`.
/// Never NULL; never free it. Thread-safe.
#[no_mangle]
pub extern "C" fn physiinter_version() -> *const c_char {
    guard_value("physiinter_version", VERSION_CSTR.as_ptr() as *const c_char, || {
        VERSION_CSTR.as_ptr() as *const c_char
    })
}

/// The ABI version of the loaded library (compare with the header's `PHYSIINTER_ABI_VERSION`).
/// Thread-safe.
#[no_mangle]
pub extern "C" fn physiinter_abi_version() -> u32 {
    guard_value("physiinter_abi_version", PHYSIINTER_ABI_VERSION, || PHYSIINTER_ABI_VERSION)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_constants_match_cargo_version() {
        let v = format!(
            "{PHYSIINTER_VERSION_MAJOR}.{PHYSIINTER_VERSION_MINOR}.{PHYSIINTER_VERSION_PATCH}"
        );
        assert_eq!(v, env!("CARGO_PKG_VERSION"), "update the PHYSIINTER_VERSION_* constants");
        let s = unsafe { std::ffi::CStr::from_ptr(physiinter_version()) };
        assert_eq!(s.to_str().unwrap(), crate::VERSION);
        assert_eq!(physiinter_abi_version(), PHYSIINTER_ABI_VERSION);
    }

    /// The header's macros (written in cbindgen.toml) must equal these constants.
    #[test]
    fn header_macros_match_constants() {
        let header = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/include/physiinter.h"));
        let define = |name: &str| -> String {
            let line = header
                .lines()
                .find(|l| l.split_whitespace().nth(1) == Some(name) && l.starts_with("#define"))
                .unwrap_or_else(|| panic!("{name} missing from include/physiinter.h"));
            line.split_whitespace().nth(2).unwrap().trim_matches('"').to_string()
        };
        assert_eq!(define("PHYSIINTER_VERSION_MAJOR"), PHYSIINTER_VERSION_MAJOR.to_string());
        assert_eq!(define("PHYSIINTER_VERSION_MINOR"), PHYSIINTER_VERSION_MINOR.to_string());
        assert_eq!(define("PHYSIINTER_VERSION_PATCH"), PHYSIINTER_VERSION_PATCH.to_string());
        assert_eq!(define("PHYSIINTER_VERSION_STRING"), crate::VERSION);
        assert_eq!(define("PHYSIINTER_ABI_VERSION"), PHYSIINTER_ABI_VERSION.to_string());
        assert_eq!(define("PHYSIINTER_NUM_JOINTS"), crate::skeleton::NUM_JOINTS.to_string());
        assert_eq!(
            define("PHYSIINTER_NUM_BODY_JOINTS"),
            crate::skeleton::NUM_BODY_JOINTS.to_string()
        );
    }
}
