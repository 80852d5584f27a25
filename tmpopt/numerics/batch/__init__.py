"""Jumps by the batch: the whole two-phase jump as one compiled kernel
(:mod:`~tmpopt.numerics.batch.kernel`, on the equations of
:mod:`~tmpopt.numerics.batch.equations`), run with a jump per SIMD lane
(:mod:`~tmpopt.numerics.batch.lanes`, on the lane code of
:mod:`~tmpopt.numerics.batch.lane_code`) or, where the machine has no lane code, mapped
over the jumpers by CasADi; :func:`~tmpopt.numerics.batch.simulate.simulate_batch`
chooses."""

from tmpopt.numerics.batch.kernel import jump_kernel
from tmpopt.numerics.batch.lanes import lane_kernel
from tmpopt.numerics.batch.simulate import BatchJump, JumpBatch, simulate_batch

__all__ = ["BatchJump", "JumpBatch", "jump_kernel", "lane_kernel", "simulate_batch"]
