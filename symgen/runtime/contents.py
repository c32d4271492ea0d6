"""What a kernel's library contains: the C defines of templates/sg_kernel.c for one
kernel, decided from what the kernel can ever run. Code it can never run is left
out (Newton's method and the variational equations without Hessians); the parts it
could run but rarely does (the variational equations, Newton's method in SIMD
packets) are left out too and compiled, once, when first called (Kernel._sibling:
a kernel with this one's code and that part). docs/guide/kernels.md tells users."""

from __future__ import annotations

from dataclasses import dataclass

from symgen.errors import InputError

AUTO = "auto"


@dataclass(frozen=True)
class Contents:
    """The optional parts compiled into one kernel's library."""

    trace_only: bool  #: trace(), derivatives() and energy() only (a scene's kernel)
    packets_only: bool  #: trace_only, and only the packet loop of trace()
    variational: bool  #: the variational equations (Kernel.variational)
    newton_packets: bool  #: Newton's method in SIMD packets (integrate(packets=True, solver="newton"))

    @property
    def defines(self) -> tuple[str, ...]:
        """The -D names, in a fixed order (they are part of the library's cache key)."""
        return tuple(name for field, name in DEFINES if getattr(self, field))


# each part's define in templates/sg_kernel.c, in the order of Contents.defines
DEFINES = (
    ("trace_only", "SG_TRACE_ONLY"),
    ("packets_only", "SG_PACKETS_ONLY"),
    ("variational", "SG_VARIATIONAL"),
    ("newton_packets", "SG_NEWTON_PACKETS"),
)


def variational_option(value) -> bool | str:
    """compile(..., variational=...): True, False or "auto"."""
    if value == AUTO and isinstance(value, str):
        return AUTO
    if isinstance(value, bool):
        return value
    raise InputError(f"variational must be 'auto', True or False, got {value!r}")


def contents(scheme, hessian: bool, trace_only: bool, variational: bool | str, newton_packets: bool) -> Contents:
    """The parts of a kernel of `scheme` (with Hessian code or not). variational:
    True compiles the variational equations in, "auto" and False leave them out;
    newton_packets: Newton's method in packets in (True) or out. Neither needs a
    define where the kernel could not run it: without Hessians, or (Newton's
    packets) for a family that has no Newton packets, or in a trace-only kernel."""
    if variational is True and not hessian:
        raise InputError(
            "variational=True needs the Hessian of H: compile with hessian=True or 'auto' (not hessian=False)"
        )
    if variational is True and trace_only:
        raise InputError("variational=True needs the integrate kernel, not a trace-only one (trace_only=True)")
    return Contents(
        trace_only=trace_only,
        # a trace-only Gauss-Legendre kernel without Hessians iterates by fixed point, so
        # it traces in packets; the one-ray-at-a-time loop is left out too
        packets_only=trace_only and scheme.family == "gauss" and not hessian,
        variational=variational is True,
        newton_packets=bool(newton_packets) and hessian and scheme.family == "gauss" and not trace_only,
    )


def needs_newton_packets(kernel, newton: bool) -> bool:
    """Whether integrating this kernel in packets with Newton's method (newton) needs
    the sibling with Newton's packets: Gauss-Legendre is the family whose lane step
    has two solvers (the others' lane steps have no solver to choose)."""
    return newton and kernel.scheme.family == "gauss" and not kernel.contents.newton_packets


def of_defines(defines) -> Contents:
    """The contents of a library compiled with these defines (a manifest's kernel)."""
    return Contents(**{field: name in defines for field, name in DEFINES})
