//! Numerical stage of the pipeline: evaluated matrices in, state space and linear analysis out.
