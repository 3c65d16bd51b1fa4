//! The MAVLink 2 signing key file, as both ends read it: the SITL (`--signing-key`) checks with
//! it, the companion (`signing_key_file`) signs with it, and they must agree on what a file means.
//!
//! The file holds 32 raw bytes, or a passphrase hashed with SHA-256 (MAVProxy's `signing setup
//! PASSPHRASE`, pymavlink's `setup_signing`), without surrounding whitespace. Like ssh with a
//! private key, a file that group or others may access is refused. The key never reaches a log,
//! an error or `Debug` output. Signing itself is the mavlink crate's (`SigningConfig`,
//! `SigningData`); this module only holds the secret.

use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

/// Length of a signing key, bytes.
pub const KEY_LEN: usize = 32;

/// A 32-byte MAVLink signing secret. Never printed.
#[derive(Clone, PartialEq, Eq)]
pub struct SigningKey([u8; KEY_LEN]);

impl fmt::Debug for SigningKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("SigningKey(<secret>)")
    }
}

/// Why a key file gave no key. Never carries the file's contents.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    /// The file cannot be read.
    #[error("signing key {path}: {source}")]
    Read {
        /// The key file.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
    /// Group or others may access the file.
    #[error(
        "signing key {path}: permissions {mode:04o} are too open: a signing key must be accessible by its owner only (chmod 600)"
    )]
    TooOpen {
        /// The key file.
        path: PathBuf,
        /// Its permission bits.
        mode: u32,
    },
    /// The file holds no key: empty, or the all-zero key (which means "signing off").
    #[error("signing key {path}: no key in the file (32 raw bytes or a passphrase, not all zero)")]
    Empty {
        /// The key file.
        path: PathBuf,
    },
}

impl SigningKey {
    /// The key `bytes`.
    pub fn from_bytes(bytes: [u8; KEY_LEN]) -> Self {
        Self(bytes)
    }

    /// SHA-256 of the passphrase: MAVProxy's `signing setup PASSPHRASE`.
    pub fn from_passphrase(passphrase: &[u8]) -> Self {
        Self(Sha256::digest(passphrase).into())
    }

    /// The key a key file holds: exactly 32 bytes are the raw key; anything else is a passphrase
    /// without surrounding whitespace (the newline an editor adds). `None` for an empty file or
    /// the all-zero key.
    pub fn from_file_contents(contents: &[u8]) -> Option<Self> {
        let key = match <[u8; KEY_LEN]>::try_from(contents) {
            Ok(raw) => Self(raw),
            Err(_) => {
                let passphrase = contents.trim_ascii();
                if passphrase.is_empty() {
                    return None;
                }
                Self::from_passphrase(passphrase)
            }
        };
        (!key.is_zero()).then_some(key)
    }

    /// Reads a key file, refusing one that group or others may access.
    pub fn load(path: &Path) -> Result<Self, KeyError> {
        let read = |source| KeyError::Read { path: path.into(), source };
        let metadata = std::fs::metadata(path).map_err(read)?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = metadata.permissions().mode() & 0o7777;
            if mode & 0o077 != 0 {
                return Err(KeyError::TooOpen { path: path.into(), mode });
            }
        }
        #[cfg(not(unix))]
        let _ = metadata;
        let contents = std::fs::read(path).map_err(read)?;
        Self::from_file_contents(&contents).ok_or_else(|| KeyError::Empty { path: path.into() })
    }

    /// The all-zero key: SETUP_SIGNING with it turns signing off (MAVProxy's `signing remove`).
    pub fn is_zero(&self) -> bool {
        self.0.iter().all(|&b| b == 0)
    }

    /// The secret, for the mavlink crate's `SigningConfig` only.
    pub fn secret(&self) -> [u8; KEY_LEN] {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_file(name: &str, contents: &[u8], mode: u32) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("depthnav-key-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, contents).unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode)).unwrap();
        }
        #[cfg(not(unix))]
        let _ = mode;
        path
    }

    #[test]
    fn passphrases_hash_as_mavproxy_and_raw_keys_stay_raw() {
        let hello = SigningKey::from_file_contents(b"hello\n").unwrap();
        assert_eq!(hello, SigningKey::from_passphrase(b"hello"));
        assert_eq!(hello.secret()[..4], [0x2c, 0xf2, 0x4d, 0xba]); // sha256("hello")
        assert_eq!(SigningKey::from_file_contents(&[5; KEY_LEN]), Some(SigningKey([5; KEY_LEN])));
        assert_eq!(SigningKey::from_file_contents(b"\n"), None);
        assert_eq!(SigningKey::from_file_contents(&[0; KEY_LEN]), None);
        assert!(SigningKey::from_bytes([0; KEY_LEN]).is_zero());
        assert_eq!(format!("{hello:?}"), "SigningKey(<secret>)");
    }

    #[cfg(unix)]
    #[test]
    fn a_key_file_others_may_read_is_refused_without_showing_the_key() {
        let open = temp_file("open.key", b"sesame-passphrase", 0o644);
        let e = SigningKey::load(&open).unwrap_err().to_string();
        assert!(e.contains("0644") && e.contains("too open"), "{e}");
        assert!(!e.contains("sesame"), "{e}");
        let private = temp_file("private.key", b"sesame-passphrase", 0o600);
        assert_eq!(
            SigningKey::load(&private).unwrap(),
            SigningKey::from_passphrase(b"sesame-passphrase")
        );
        let empty = temp_file("empty.key", b"", 0o600);
        let e = SigningKey::load(&empty).unwrap_err().to_string();
        assert!(e.contains("no key"), "{e}");
        let missing = SigningKey::load(Path::new("/nonexistent/depthnav.key")).unwrap_err();
        assert!(matches!(missing, KeyError::Read { .. }));
        std::fs::remove_dir_all(open.parent().unwrap()).unwrap();
    }
}
