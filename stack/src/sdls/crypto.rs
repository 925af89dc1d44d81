//! The cryptographic primitives an SA can name, over RustCrypto: AES-256-GCM (authenticated
//! encryption, GMAC authentication, and its counter-mode keystream for encryption only),
//! AES-256-CBC (encryption only), AES-256-CMAC and HMAC-SHA-256 (authentication). Each SA gets a
//! [`Cipher`] with the expanded key, built once when the SA is started; AES round keys and CMAC
//! state are zeroized on drop by the crates' `zeroize` features.

use aes::cipher::array::Array;
use aes::cipher::{BlockModeDecrypt, BlockModeEncrypt, InnerIvInit};
use aes::Aes256;
use aes_gcm::aead::consts::{U12, U13, U14, U15, U16};
use aes_gcm::aead::{AeadInOut, KeyInit};
use aes_gcm::AesGcm;
use cmac::{Cmac, Mac};
use hmac::Hmac;
use sha2::Sha256;

use super::keys::SecretKey;
use super::sa::Algorithm;
use super::SdlsError;

/// GCM initialization vector length: 96 bits, the length SP 800-38D §5.2.1.1 recommends.
pub const GCM_IV_LEN: usize = 12;
/// AES block length in octets (FIPS 197).
pub const AES_BLOCK_LEN: usize = 16;
/// Shortest GCM tag `aes-gcm` computes; SP 800-38D §5.2.1.2 allows 96..=128 bits (and 32/64 bits
/// only under restrictions we do not take on).
pub const GCM_MIN_TAG_LEN: usize = 12;
/// CMAC tag length: the AES block (SP 800-38B §6.2).
pub const CMAC_LEN: usize = 16;
/// HMAC-SHA-256 tag length (FIPS 198-1, FIPS 180-4).
pub const HMAC_SHA256_LEN: usize = 32;

type Gcm<T> = AesGcm<Aes256, U12, T>;

/// AES-256-GCM with the SA's tag length; `aes-gcm` fixes the tag length in the type.
#[derive(Clone)]
enum GcmCipher {
    T12(Gcm<U12>),
    T13(Gcm<U13>),
    T14(Gcm<U14>),
    T15(Gcm<U15>),
    T16(Gcm<U16>),
}

macro_rules! with_gcm {
    ($cipher:expr, $c:ident => $body:expr) => {
        match $cipher {
            GcmCipher::T12($c) => $body,
            GcmCipher::T13($c) => $body,
            GcmCipher::T14($c) => $body,
            GcmCipher::T15($c) => $body,
            GcmCipher::T16($c) => $body,
        }
    };
}

impl GcmCipher {
    fn new(key: &SecretKey, tag_len: usize) -> Option<Self> {
        let k = key.expose_secret().into();
        Some(match tag_len {
            12 => Self::T12(Gcm::new(k)),
            13 => Self::T13(Gcm::new(k)),
            14 => Self::T14(Gcm::new(k)),
            15 => Self::T15(Gcm::new(k)),
            // Encryption only has no tag; the keystream does not depend on the tag length.
            0 | 16 => Self::T16(Gcm::new(k)),
            _ => return None,
        })
    }

    fn seal(&self, iv: &[u8; GCM_IV_LEN], aad: &[u8], buf: &mut [u8], tag: &mut [u8]) {
        let nonce = iv.into();
        with_gcm!(self, c => {
            // Infallible for inputs shorter than the 2^36-octet GCM limit.
            if let Ok(t) = c.encrypt_inout_detached(nonce, aad, buf.into()) {
                let n = tag.len().min(t.len());
                tag[..n].copy_from_slice(&t[..n]);
            }
        })
    }

    fn open(&self, iv: &[u8; GCM_IV_LEN], aad: &[u8], buf: &mut [u8], tag: &[u8]) -> bool {
        let nonce = iv.into();
        with_gcm!(self, c => {
            let Ok(tag) = tag.try_into() else {
                return false;
            };
            c.decrypt_inout_detached(nonce, aad, buf.into(), tag).is_ok()
        })
    }
}

/// An SA's algorithm keyed with its key: what SDLS's TC and TM processing call per frame.
/// `Debug` names the algorithm only.
#[derive(Clone)]
pub struct Cipher {
    kind: CipherKind,
}

#[derive(Clone)]
enum CipherKind {
    Gcm(GcmCipher),
    Cbc(Box<(aes::Aes256Enc, aes::Aes256Dec)>),
    Cmac(Cmac<Aes256>),
    Hmac(Hmac<Sha256>),
    Clear,
}

impl std::fmt::Debug for Cipher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = match self.kind {
            CipherKind::Gcm(_) => "AES-256-GCM",
            CipherKind::Cbc(_) => "AES-256-CBC",
            CipherKind::Cmac(_) => "AES-256-CMAC",
            CipherKind::Hmac(_) => "HMAC-SHA-256",
            CipherKind::Clear => "clear",
        };
        write!(f, "Cipher({name})")
    }
}

impl Cipher {
    /// Expands `key` for `algorithm` with a `mac_len`-octet MAC (0 for encryption only).
    pub fn new(algorithm: Algorithm, key: &SecretKey, mac_len: usize) -> Result<Self, SdlsError> {
        let kind = match algorithm {
            Algorithm::Aes256Gcm | Algorithm::Aes256Gmac => {
                CipherKind::Gcm(GcmCipher::new(key, mac_len).ok_or(SdlsError::SaConfig {
                    field: "MAC length",
                    why: "AES-GCM tags are 12..=16 octets",
                })?)
            }
            Algorithm::Aes256Cbc => {
                let k = key.expose_secret().into();
                CipherKind::Cbc(Box::new((aes::Aes256Enc::new(k), aes::Aes256Dec::new(k))))
            }
            Algorithm::Aes256Cmac => {
                CipherKind::Cmac(<Cmac<Aes256> as KeyInit>::new(key.expose_secret().into()))
            }
            Algorithm::HmacSha256 => CipherKind::Hmac(
                <Hmac<Sha256> as KeyInit>::new_from_slice(key.expose_secret()).map_err(|_| {
                    SdlsError::KeyLength {
                        len: 0,
                        expected: 32,
                    }
                })?,
            ),
            Algorithm::Clear => CipherKind::Clear,
        };
        Ok(Self { kind })
    }

    /// Authenticated encryption in place: `buf` plaintext -> ciphertext, tag into `tag`.
    pub fn aead_seal(&self, iv: &[u8; GCM_IV_LEN], aad: &[u8], buf: &mut [u8], tag: &mut [u8]) {
        if let CipherKind::Gcm(c) = &self.kind {
            c.seal(iv, aad, buf, tag);
        }
    }

    /// Authenticated decryption in place; `false` (and `buf` unspecified) if the tag is wrong.
    pub fn aead_open(&self, iv: &[u8; GCM_IV_LEN], aad: &[u8], buf: &mut [u8], tag: &[u8]) -> bool {
        match &self.kind {
            CipherKind::Gcm(c) => c.open(iv, aad, buf, tag),
            _ => false,
        }
    }

    /// Encryption without authentication: GCM's counter-mode keystream (counter blocks from
    /// IV || 2, SP 800-38D §7.1 step 5) XORed over `buf`; the same call decrypts.
    pub fn gcm_keystream(&self, iv: &[u8; GCM_IV_LEN], buf: &mut [u8]) {
        if let CipherKind::Gcm(c) = &self.kind {
            let mut unused = [0u8; 16];
            c.seal(iv, &[], buf, &mut unused);
        }
    }

    /// AES-256-CBC encryption in place of whole blocks (SP 800-38A §6.2).
    pub fn cbc_encrypt(&self, iv: &[u8; AES_BLOCK_LEN], buf: &mut [u8]) {
        if let CipherKind::Cbc(keys) = &self.kind {
            let (blocks, _) = Array::slice_as_chunks_mut(buf);
            cbc::Encryptor::inner_iv_init(keys.0.clone(), iv.into()).encrypt_blocks(blocks);
        }
    }

    /// AES-256-CBC decryption in place of whole blocks (SP 800-38A §6.2).
    pub fn cbc_decrypt(&self, iv: &[u8; AES_BLOCK_LEN], buf: &mut [u8]) {
        if let CipherKind::Cbc(keys) = &self.kind {
            let (blocks, _) = Array::slice_as_chunks_mut(buf);
            cbc::Decryptor::inner_iv_init(keys.1.clone(), iv.into()).decrypt_blocks(blocks);
        }
    }

    /// The MAC over `chunks` (the masked authentication payload), truncated to `tag.len()`
    /// octets keeping the most significant ones (355.0-B-2 PICS A7.1.1/16). GMAC takes the
    /// payload as GCM additional data with an empty plaintext (SP 800-38D §3).
    pub fn mac(&self, iv: &[u8; GCM_IV_LEN], payload: &[u8], tag: &mut [u8]) {
        match &self.kind {
            CipherKind::Gcm(c) => c.seal(iv, payload, &mut [], tag),
            CipherKind::Cmac(m) => {
                let out = m.clone().chain_update(payload).finalize().into_bytes();
                let n = tag.len().min(out.len());
                tag[..n].copy_from_slice(&out[..n]);
            }
            CipherKind::Hmac(m) => {
                let out = m.clone().chain_update(payload).finalize().into_bytes();
                let n = tag.len().min(out.len());
                tag[..n].copy_from_slice(&out[..n]);
            }
            CipherKind::Cbc(_) | CipherKind::Clear => {}
        }
    }

    /// Checks a (possibly truncated) MAC in constant time.
    pub fn verify_mac(&self, iv: &[u8; GCM_IV_LEN], payload: &[u8], tag: &[u8]) -> bool {
        match &self.kind {
            CipherKind::Gcm(c) => c.open(iv, payload, &mut [], tag),
            CipherKind::Cmac(m) => m
                .clone()
                .chain_update(payload)
                .verify_truncated_left(tag)
                .is_ok(),
            CipherKind::Hmac(m) => m
                .clone()
                .chain_update(payload)
                .verify_truncated_left(tag)
                .is_ok(),
            CipherKind::Clear => tag.is_empty(),
            CipherKind::Cbc(_) => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fails to compile if a keyed state this module holds stops wiping itself on drop (the
    /// crates' `zeroize` features; 355.0-B-2 §6.4 keeps keys confidential).
    #[test]
    fn keyed_states_zeroize_on_drop() {
        fn wipes<T: zeroize::ZeroizeOnDrop>() {}
        wipes::<aes::Aes256Enc>();
        wipes::<aes::Aes256Dec>();
        wipes::<Gcm<U16>>();
        // The MAC wrappers hold their keyed state in these cores (CMAC's subkeys and cipher;
        // HMAC's inner and outer SHA-256 states), which wipe themselves.
        wipes::<cmac::block_api::CmacCore<Aes256>>();
        wipes::<<Sha256 as hmac::EagerHash>::Core>();
    }
}
