//! The whole linear analysis of one model, sharing the modal decomposition between poles,
//! modes and zeros.

use nalgebra::DMatrix;

use super::poles::second_order_poles;
use super::zeros::{ZeroReuse, siso_zeros_with};
use super::{C64, Modal, Mode, Result, SecondOrder, SisoZeros, TransferFunction, modes_from_poles};

/// Poles, undamped modes and pole-derived modes of a model; SISO zeros and transfer
/// functions on demand.
#[derive(Debug, Clone)]
pub struct Analysis {
    system: SecondOrder,
    modal: Modal,
    damping_in_modes: DMatrix<f64>,
    poles: Vec<C64>,
    modes: Vec<Mode>,
}

/// Zeros and transfer function of one (input, output) pair.
#[derive(Debug, Clone, PartialEq)]
pub struct SisoAnalysis {
    /// Index of the input (column of B).
    pub input: usize,
    /// Index of the output (row of Cq, Cv).
    pub output: usize,
    /// The transmission zeros of the pair, with their error estimates.
    pub zeros: SisoZeros,
    /// χ(s)/γ(s) built from the zeros, gain and poles (reported, never rooted).
    pub transfer_function: TransferFunction,
}

impl Analysis {
    /// Modal analysis (`Kφ = ω²Mφ`), poles and modes of `system`.
    pub fn new(system: SecondOrder) -> Result<Self> {
        let (modal, damping_in_modes, poles) = second_order_poles(
            system.m(),
            system.mass_cholesky(),
            system.d(),
            system.k(),
            "stiffness",
        )?;
        let modes = modes_from_poles(&poles);
        Ok(Self {
            system,
            modal,
            damping_in_modes,
            poles,
            modes,
        })
    }

    /// The analysed model.
    pub fn system(&self) -> &SecondOrder {
        &self.system
    }
    /// Undamped natural frequencies and mass-normalised mode shapes.
    pub fn modal(&self) -> &Modal {
        &self.modal
    }
    /// The damping matrix in the coordinates of the undamped modes, `ΦᵀDΦ` (not the
    /// modal damping a file adds: that is [`crate::modal::modal_damping`]).
    pub fn damping_in_modes(&self) -> &DMatrix<f64> {
        &self.damping_in_modes
    }
    /// Poles (eigenvalues of `A`), canonical order, pairs exactly conjugate.
    pub fn poles(&self) -> &[C64] {
        &self.poles
    }
    /// Natural frequency and damping ratio per pole pair / real pole.
    pub fn modes(&self) -> &[Mode] {
        &self.modes
    }

    /// Transmission zeros of (input, output).
    pub fn zeros(&self, input: usize, output: usize) -> Result<SisoZeros> {
        siso_zeros_with(
            &self.system,
            &self.modal,
            &self.damping_in_modes,
            input,
            output,
            None,
        )
    }

    /// [`Analysis::zeros`], reusing the zeros of an earlier analysis where the pair's
    /// constrained quadratic is bit for bit the same ([`ZeroReuse`]; a sweep keeps one per
    /// thread). The result is identical to [`Analysis::zeros`].
    pub fn zeros_reusing(
        &self,
        input: usize,
        output: usize,
        reuse: &mut ZeroReuse,
    ) -> Result<SisoZeros> {
        siso_zeros_with(
            &self.system,
            &self.modal,
            &self.damping_in_modes,
            input,
            output,
            Some(reuse),
        )
    }

    /// Zeros and transfer-function polynomials of (input, output). Fails with
    /// [`super::LinearError::NonFiniteResult`] when the coefficients overflow `f64`
    /// (very high degree); [`Analysis::zeros`] still works then.
    pub fn siso(&self, input: usize, output: usize) -> Result<SisoAnalysis> {
        let zeros = self.zeros(input, output)?;
        let transfer_function = TransferFunction::from_poles_zeros(&self.poles, &zeros)?;
        Ok(SisoAnalysis {
            input,
            output,
            zeros,
            transfer_function,
        })
    }
}
