"""What ``alvap pil`` (harness/cli/pil.py) flies and how it reports: the
images (core, arithmetic, variant), the Markdown of the figures per core
(text/data/bss, the step's stack, emulated instructions per step, link round
trips per second) and the verdict on the equivalence of the commands
(bit-exact for fixed point; max difference in rad and ULP for float).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from . import flights

#: (core, arithmetic, variant) of every image.
ALL_IMAGES = (("m0", "fixed", "fixed"), ("m3", "fixed", "fixed"), ("m4", "fixed", "fixed"),
              ("m4f", "float", "float"), ("m4f", "float", "float_fma"))

NOTE = ("Instructions are emulated instruction counts (QEMU -icount shift=0, SysTick "
        "calibrated on the target), not cycles of a real part.")


def images_for(cores: list[str], fma: bool) -> list[tuple[str, str, str]]:
    out = [x for x in ALL_IMAGES if x[0] in cores or (x[0] == "m4f" and "m4" in cores
                                                       and "m4f" not in cores)]
    return [x for x in out if fma or x[2] != "float_fma"]


def markdown(figs: list[flights.ImageFigures], results: list[flights.FlightResult]) -> str:
    from . import flights

    lines = ["## Images", "", *flights.images_table(figs), "",
             "## Flights against the host build", "", *flights.flights_table(results), "",
             NOTE, ""]
    return "\n".join(lines)


def verdict(results: list[flights.FlightResult]) -> list[str]:
    """The failures: a fixed or float (-ffp-contract=off) image not bit-exact."""
    return [f"{r.image} {r.controller} {r.case}: {r.mismatches} commands differ from the host "
            f"build (max {r.max_diff_rad:.3g} rad)"
            for r in results if not r.bit_exact and not r.image.endswith("float_fma")]
