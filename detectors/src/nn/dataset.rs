//! Training data: a small [`Dataset`] trait, an in-memory implementation, the seeded
//! train/validation split, per-epoch shuffling and batch assembly.

use rand::seq::SliceRandom;
use rand::{SeedableRng, rngs::StdRng};

use super::Nhwc;
use super::train_error::{Result, TrainError, check_shape};

/// Shape of one sample, `[h, w, c]`.
pub type SampleShape = [usize; 3];

/// Numbered (input, target) image pairs of fixed shapes.
pub trait Dataset {
    /// Number of samples.
    fn len(&self) -> usize;
    /// Holds no samples.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// `[h, w, c]` of every input image.
    fn input_shape(&self) -> SampleShape;
    /// `[h, w, c]` of every target image.
    fn target_shape(&self) -> SampleShape;
    /// Writes sample `index` into `input` and `target` (lengths `h * w * c` of the shapes).
    fn write_sample(&self, index: usize, input: &mut [f32], target: &mut [f32]) -> Result<()>;
}

/// (input, target) pairs held in two contiguous NHWC buffers, one image per batch index.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct InMemoryDataset {
    inputs: Nhwc,
    targets: Nhwc,
}

impl InMemoryDataset {
    /// `inputs` and `targets` hold the same number of images (`n`), each of its own shape.
    pub fn new(inputs: Nhwc, targets: Nhwc) -> Result<Self> {
        check_shape("dataset: number of targets vs inputs", &[inputs.n], &[targets.n])?;
        for t in [&inputs, &targets] {
            check_shape("dataset: buffer vs shape", &[t.n * t.h * t.w * t.c], &[t.len()])?;
        }
        Ok(Self { inputs, targets })
    }

    /// Stacks single images (`n == 1` each, all of one shape per side).
    pub fn from_pairs(pairs: &[(Nhwc, Nhwc)]) -> Result<Self> {
        let Some((first_in, first_t)) = pairs.first() else {
            return Err(TrainError::EmptyDataset { what: "no (input, target) pairs".into() });
        };
        let mut inputs = Nhwc::zeros(0, first_in.h, first_in.w, first_in.c);
        let mut targets = Nhwc::zeros(0, first_t.h, first_t.w, first_t.c);
        for (input, target) in pairs {
            for (side, t) in [(&mut inputs, input), (&mut targets, target)] {
                check_shape("dataset: pair image", &[1, side.h, side.w, side.c], &shape(t))?;
                check_shape("dataset: pair buffer", &[side.h * side.w * side.c], &[t.len()])?;
                side.data.extend_from_slice(&t.data);
                side.n += 1;
            }
        }
        Ok(Self { inputs, targets })
    }

    /// All inputs, NHWC.
    pub fn inputs(&self) -> &Nhwc {
        &self.inputs
    }

    /// All targets, NHWC.
    pub fn targets(&self) -> &Nhwc {
        &self.targets
    }
}

fn shape(t: &Nhwc) -> [usize; 4] {
    [t.n, t.h, t.w, t.c]
}

impl Dataset for InMemoryDataset {
    fn len(&self) -> usize {
        self.inputs.n
    }
    fn input_shape(&self) -> SampleShape {
        [self.inputs.h, self.inputs.w, self.inputs.c]
    }
    fn target_shape(&self) -> SampleShape {
        [self.targets.h, self.targets.w, self.targets.c]
    }
    fn write_sample(&self, index: usize, input: &mut [f32], target: &mut [f32]) -> Result<()> {
        if index >= self.len() {
            return Err(TrainError::SampleOutOfRange { index, len: self.len() });
        }
        for (src, dst) in [(&self.inputs, input), (&self.targets, target)] {
            let size = src.h * src.w * src.c;
            check_shape("dataset: sample buffer", &[size], &[dst.len()])?;
            dst.copy_from_slice(&src.data[index * size..(index + 1) * size]);
        }
        Ok(())
    }
}

/// A seed for stream `stream`, item `index`, derived from `seed` by SplitMix64 (so the epoch
/// order depends only on the master seed and the epoch number: resuming needs no RNG state).
pub fn derive_seed(seed: u64, stream: u64, index: u64) -> u64 {
    let mix = |mut z: u64| {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    mix(mix(mix(seed) ^ stream) ^ index)
}

const SPLIT_STREAM: u64 = 1;
const SHUFFLE_STREAM: u64 = 2;

/// Sample indices of a seeded train/validation split: `round(len · val_fraction)` samples, drawn
/// by a seeded shuffle, go to validation; both lists come back sorted.
pub fn split_indices(len: usize, val_fraction: f64, seed: u64) -> Result<(Vec<usize>, Vec<usize>)> {
    if !(0.0..1.0).contains(&val_fraction) {
        return Err(TrainError::InvalidConfig {
            field: "val_fraction",
            reason: format!("must be in [0, 1), got {val_fraction}"),
        });
    }
    let n_val = (len as f64 * val_fraction).round() as usize;
    if len == n_val {
        return Err(TrainError::EmptyDataset {
            what: format!("no training samples left ({len} samples, {n_val} for validation)"),
        });
    }
    let mut order: Vec<usize> = (0..len).collect();
    order.shuffle(&mut StdRng::seed_from_u64(derive_seed(seed, SPLIT_STREAM, 0)));
    let (mut val, mut train) = (order[..n_val].to_vec(), order[n_val..].to_vec());
    val.sort_unstable();
    train.sort_unstable();
    Ok((train, val))
}

/// The order in which epoch `epoch` visits `indices`: a shuffle seeded by `(seed, epoch)`.
pub fn epoch_order(indices: &[usize], seed: u64, epoch: usize) -> Vec<usize> {
    let mut order = indices.to_vec();
    order.shuffle(&mut StdRng::seed_from_u64(derive_seed(seed, SHUFFLE_STREAM, epoch as u64)));
    order
}

/// Assembles the samples `indices` into one input and one target batch, reusing the buffers.
pub fn gather_batch(
    data: &dyn Dataset,
    indices: &[usize],
    input: &mut Nhwc,
    target: &mut Nhwc,
) -> Result<()> {
    let ([ih, iw, ic], [th, tw, tc]) = (data.input_shape(), data.target_shape());
    input.resize(indices.len(), ih, iw, ic);
    target.resize(indices.len(), th, tw, tc);
    let (isize, tsize) = (ih * iw * ic, th * tw * tc);
    let chunks = input.data.chunks_exact_mut(isize).zip(target.data.chunks_exact_mut(tsize));
    for (&index, (i, t)) in indices.iter().zip(chunks) {
        data.write_sample(index, i, t)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn numbered(len: usize) -> InMemoryDataset {
        let inputs = Nhwc::from_vec(len, 1, 1, 2, (0..2 * len).map(|v| v as f32).collect());
        let targets = Nhwc::from_vec(len, 1, 1, 1, (0..len).map(|v| v as f32).collect());
        InMemoryDataset::new(inputs, targets).unwrap()
    }

    #[test]
    fn split_is_seeded_disjoint_and_complete() {
        let (train, val) = split_indices(10, 0.25, 3).unwrap();
        assert_eq!(val.len(), 3); // round(2.5) away from zero
        let mut all: Vec<usize> = train.iter().chain(&val).copied().collect();
        all.sort_unstable();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        assert_eq!(split_indices(10, 0.25, 3).unwrap(), (train.clone(), val.clone()));
        let other = (0..20).map(|s| split_indices(10, 0.25, s).unwrap().1);
        assert!(other.collect::<std::collections::BTreeSet<_>>().len() > 1);
        assert_eq!(split_indices(4, 0.0, 1).unwrap(), (vec![0, 1, 2, 3], vec![]));
        assert!(split_indices(1, 0.5, 1).is_err());
        assert!(split_indices(4, 1.0, 1).is_err() && split_indices(4, f64::NAN, 1).is_err());
    }

    #[test]
    fn epoch_orders_are_permutations_that_differ_by_epoch() {
        let indices: Vec<usize> = (0..50).collect();
        let (a, b) = (epoch_order(&indices, 9, 0), epoch_order(&indices, 9, 1));
        assert_ne!(a, b);
        assert_eq!(a, epoch_order(&indices, 9, 0));
        let mut sorted = a.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, indices);
    }

    #[test]
    fn gather_copies_the_samples_in_order() {
        let data = numbered(5);
        let (mut input, mut target) = (Nhwc::default(), Nhwc::default());
        gather_batch(&data, &[3, 1], &mut input, &mut target).unwrap();
        assert_eq!((input.n, input.c, input.data.clone()), (2, 2, vec![6.0, 7.0, 2.0, 3.0]));
        assert_eq!(target.data, vec![3.0, 1.0]);
        let err = gather_batch(&data, &[5], &mut input, &mut target).unwrap_err();
        assert!(matches!(err, TrainError::SampleOutOfRange { index: 5, len: 5 }));
    }

    #[test]
    fn from_pairs_checks_shapes() {
        let pair = |w| (Nhwc::zeros(1, 2, w, 1), Nhwc::zeros(1, 2, w, 1));
        assert_eq!(InMemoryDataset::from_pairs(&[pair(3), pair(3)]).unwrap().len(), 2);
        assert!(InMemoryDataset::from_pairs(&[pair(3), pair(4)]).is_err());
        assert!(InMemoryDataset::from_pairs(&[]).is_err());
        let bad = Nhwc::zeros(2, 1, 1, 1);
        assert!(InMemoryDataset::new(bad, Nhwc::zeros(3, 1, 1, 1)).is_err());
    }
}
