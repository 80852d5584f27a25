"""Jumps by the batch: the whole two-phase jump as one compiled kernel
(:mod:`~tmpopt.numerics.batch.kernel`, on the equations of
:mod:`~tmpopt.numerics.batch.equations`), mapped over the jumpers of a batch by
:func:`~tmpopt.numerics.batch.simulate.simulate_batch`."""

from tmpopt.numerics.batch.kernel import jump_kernel
from tmpopt.numerics.batch.simulate import BatchJump, JumpBatch, simulate_batch

__all__ = ["BatchJump", "JumpBatch", "jump_kernel", "simulate_batch"]
