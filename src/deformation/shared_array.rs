//! Read-only arrays of numbers that either own their values or lie where
//! they are in shared bytes: the deformation space's basis (120 MB) is used
//! in the memory map of its cache file instead of being copied out of it
//! (the copy and its page faults were most of a cache load).

use std::sync::Arc;

/// Bytes shared by the arrays that lie in them: a cache file's memory map,
/// or a buffer.
pub type SharedBytes = Arc<dyn AsRef<[u8]> + Send + Sync>;

/// The alignment of arrays in a cache file and of [`SharedArray::copied`].
pub const ALIGN: usize = 64;

/// A copy of `bytes` that starts at a multiple of [`ALIGN`] in memory, as a
/// memory map does.
pub fn aligned_copy(bytes: &[u8]) -> SharedBytes {
    let mut buf = vec![0u8; bytes.len() + ALIGN];
    let offset = buf.as_ptr().align_offset(ALIGN).min(ALIGN);
    buf[offset..offset + bytes.len()].copy_from_slice(bytes);
    Arc::new(AlignedBytes {
        buf,
        offset,
        len: bytes.len(),
    })
}

/// A buffer seen from an aligned offset (a `Vec`'s heap block never moves).
struct AlignedBytes {
    buf: Vec<u8>,
    offset: usize,
    len: usize,
}

impl AsRef<[u8]> for AlignedBytes {
    fn as_ref(&self) -> &[u8] {
        &self.buf[self.offset..self.offset + self.len]
    }
}

/// The numbers an array may hold: plain `f32` / `f64`, every bit pattern a
/// value, stored little-endian.
pub trait Number: Copy + Send + Sync + 'static + private::Sealed {
    const BYTES: usize;
    fn from_le(bytes: &[u8]) -> Self;
    fn ne_bytes(self) -> impl AsRef<[u8]>;
    fn finite(self) -> bool;
}

mod private {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

impl Number for f32 {
    const BYTES: usize = 4;
    fn from_le(bytes: &[u8]) -> Self {
        f32::from_le_bytes(bytes.try_into().expect("4 bytes"))
    }
    fn ne_bytes(self) -> impl AsRef<[u8]> {
        self.to_ne_bytes()
    }
    fn finite(self) -> bool {
        self.is_finite()
    }
}

impl Number for f64 {
    const BYTES: usize = 8;
    fn from_le(bytes: &[u8]) -> Self {
        f64::from_le_bytes(bytes.try_into().expect("8 bytes"))
    }
    fn ne_bytes(self) -> impl AsRef<[u8]> {
        self.to_ne_bytes()
    }
    fn finite(self) -> bool {
        self.is_finite()
    }
}

/// Whether every value is finite: in blocks of 64 tested without an early
/// exit inside a block, which vectorises (the check of a cache load's 120
/// MB, one value at a time, was a twentieth of a `fit --example` process).
fn all_finite<T: Number>(values: &[T]) -> bool {
    values
        .chunks(64)
        .all(|block| block.iter().map(|v| u32::from(!v.finite())).sum::<u32>() == 0)
}

/// A read-only array of `T` (derefs to `&[T]`).
pub enum SharedArray<T: Number> {
    Owned(Vec<T>),
    /// `len` values from byte `start` of `bytes` (aligned for `T`).
    InBytes {
        bytes: SharedBytes,
        start: usize,
        len: usize,
    },
}

impl<T: Number> SharedArray<T> {
    /// `len` little-endian values from byte `start` of `bytes`, every one
    /// finite, or why not. They stay where they are when the platform is
    /// little-endian and `start` is aligned for `T`; otherwise they are
    /// decoded into an owned array.
    pub fn from_bytes(bytes: &SharedBytes, start: usize, len: usize) -> Result<Self, String> {
        let all: &[u8] = (**bytes).as_ref();
        let end = len
            .checked_mul(T::BYTES)
            .and_then(|k| k.checked_add(start))
            .ok_or("length overflow")?;
        let raw = all.get(start..end).ok_or("truncated payload")?;
        let in_place = cfg!(target_endian = "little")
            && raw.as_ptr().align_offset(std::mem::align_of::<T>()) == 0;
        let array = if in_place {
            Self::InBytes {
                bytes: bytes.clone(),
                start,
                len,
            }
        } else {
            Self::Owned(raw.chunks_exact(T::BYTES).map(T::from_le).collect())
        };
        if !all_finite(&array) {
            return Err("non-finite number".into());
        }
        Ok(array)
    }

    /// A copy of `values` in fresh bytes aligned to 64, as arrays read from
    /// a cache file lie (so that faer's kernels see the same alignment
    /// either way).
    pub fn copied(values: &[T]) -> Self {
        let mut buf = vec![0u8; values.len() * T::BYTES + ALIGN];
        let offset = buf.as_ptr().align_offset(ALIGN).min(ALIGN);
        for (chunk, v) in buf[offset..].chunks_exact_mut(T::BYTES).zip(values) {
            chunk.copy_from_slice(v.ne_bytes().as_ref());
        }
        Self::InBytes {
            bytes: Arc::new(AlignedBytes {
                buf,
                offset,
                len: values.len() * T::BYTES,
            }),
            start: 0,
            len: values.len(),
        }
    }

    /// The values.
    pub fn as_slice(&self) -> &[T] {
        match self {
            Self::Owned(v) => v,
            Self::InBytes { bytes, start, len } => {
                let raw = &(**bytes).as_ref()[*start..*start + *len * T::BYTES];
                // SAFETY: the range lies in the bytes, is aligned for `T` and
                // holds `T`'s native bytes (`from_bytes` checked it, on a
                // little-endian platform; `copied` wrote them so);
                // `T` is f32 or f64, for which every bit pattern is a value;
                // the bytes are shared read-only and live as long as `self`.
                unsafe { std::slice::from_raw_parts(raw.as_ptr().cast::<T>(), *len) }
            }
        }
    }

    /// Whether the values lie in shared bytes (not copied).
    pub fn is_in_bytes(&self) -> bool {
        matches!(self, Self::InBytes { .. })
    }
}

impl<T: Number> std::ops::Deref for SharedArray<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        self.as_slice()
    }
}

/// A column-major `(rows x cols)` f64 matrix in a [`SharedArray`], seen
/// through faer's `MatRef`.
pub struct SharedMatrix {
    rows: usize,
    cols: usize,
    values: SharedArray<f64>,
}

impl SharedMatrix {
    /// Copies `m` (columns contiguous, in order; [`SharedArray::copied`]).
    pub fn from_mat(m: &faer::Mat<f64>) -> Self {
        let mut values = Vec::with_capacity(m.nrows() * m.ncols());
        for c in 0..m.ncols() {
            values.extend(m.col(c).iter().copied());
        }
        Self {
            rows: m.nrows(),
            cols: m.ncols(),
            values: SharedArray::copied(&values),
        }
    }

    /// `values` as a column-major `(rows x cols)` matrix, or why not.
    pub fn new(rows: usize, cols: usize, values: SharedArray<f64>) -> Result<Self, String> {
        if rows.checked_mul(cols) != Some(values.len()) {
            return Err(format!(
                "{} values for a {rows}x{cols} matrix",
                values.len()
            ));
        }
        Ok(Self { rows, cols, values })
    }

    pub fn view(&self) -> faer::MatRef<'_, f64> {
        faer::MatRef::from_column_major_slice(self.values.as_slice(), self.rows, self.cols)
    }

    /// The values, column after column.
    pub fn values(&self) -> &SharedArray<f64> {
        &self.values
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_in_bytes_read_as_decoded_values() {
        let values = [1.5f64, -2.25, 3.0e-7, 4.0];
        let mut raw = vec![0u8; 8];
        for v in values {
            raw.extend_from_slice(&v.to_le_bytes());
        }
        let bytes: SharedBytes = Arc::new(raw);
        let a = SharedArray::<f64>::from_bytes(&bytes, 8, 4).unwrap();
        assert!(a.is_in_bytes());
        assert_eq!(&a[..], &values);
        // Misaligned: decoded into an owned copy, the same values.
        let mut raw = vec![0u8; 3];
        for v in values {
            raw.extend_from_slice(&v.to_le_bytes());
        }
        let bytes: SharedBytes = Arc::new(raw);
        let b = SharedArray::<f64>::from_bytes(&bytes, 3, 4).unwrap();
        assert!(!b.is_in_bytes());
        assert_eq!(&b[..], &values);
        let c = SharedArray::copied(&values);
        assert!(c.is_in_bytes());
        assert!((c.as_ptr() as usize).is_multiple_of(ALIGN));
        assert_eq!(&c[..], &values);
    }

    #[test]
    fn short_or_non_finite_bytes_are_refused() {
        let mut raw = vec![0u8; 8];
        raw.extend_from_slice(&f32::NAN.to_le_bytes());
        let bytes: SharedBytes = Arc::new(raw);
        assert!(SharedArray::<f32>::from_bytes(&bytes, 8, 1).is_err());
        assert!(SharedArray::<f32>::from_bytes(&bytes, 8, 2).is_err());
        assert!(SharedArray::<f32>::from_bytes(&bytes, usize::MAX, 2).is_err());
        assert!(SharedArray::<f32>::from_bytes(&bytes, 0, 2).is_ok());
    }

    #[test]
    fn a_shared_matrix_is_column_major() {
        let m = faer::Mat::from_fn(3, 2, |i, j| (10 * i + j) as f64);
        let s = SharedMatrix::from_mat(&m);
        assert_eq!(s.view()[(2, 1)], 21.0);
        assert_eq!(&s.values()[..], &[0.0, 10.0, 20.0, 1.0, 11.0, 21.0]);
        assert!(SharedMatrix::new(2, 2, SharedArray::Owned(vec![0.0; 3])).is_err());
    }
}
