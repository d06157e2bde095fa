"""The DBC quantization of the direct path: :func:`quantize_input` /
:func:`quantize_output` apply the same scaling the bus applies
(``harness.sim.runner.run(..., input_filter=quantize_input,
output_filter=quantize_output)``), so lockstep CAN runs compare bit for bit
with ctypes runs."""

from __future__ import annotations

from functools import cache

from harness.backends.base import ControllerInput, ControllerOutput

from .codec import CMD, INPUT_SIGNALS, Codec


@cache
def shared_codec() -> Codec:
    """The codec of the shipped DBC, built once."""
    return Codec()


def quantize_input(inp: ControllerInput) -> ControllerInput:
    """The inputs as the node decodes them from the bus (float64)."""
    c = shared_codec()
    vals = {f: c.quantize(m, s, getattr(inp, f)) for f, (m, s) in INPUT_SIGNALS.items()}
    return ControllerInput(**vals)


def quantize_output(out: ControllerOutput) -> ControllerOutput:
    """The command as the plant decodes it from the bus."""
    return out._replace(delta_c=shared_codec().quantize(CMD, "DeltaC", out.delta_c))
