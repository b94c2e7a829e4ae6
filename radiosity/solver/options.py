"""The settings of the hierarchical solver (:func:`radiosity.solver.hierarchical.solve`).

Each field is an :class:`~radiosity.options.Option`: the command line's ``radiosity solve``
flags and a variant's ``solver`` table are built from these fields, and a value is checked
when the object is made.
"""

from __future__ import annotations

from dataclasses import dataclass

from radiosity.options import check_fields, option_field


@dataclass
class SolveOptions:
    """Settings of the hierarchical solver, each an :class:`~radiosity.options.Option` (checked
    when the object is made; the command line's ``radiosity solve`` flags and a variant's
    ``solver`` table are built from these fields)."""

    bf_eps: float = option_field(
        1e-4, "link refinement threshold on a link's transported power, as a fraction of the emitted power "
        "that reaches the scene's surfaces (light leaving through openings does not count; 1 or more "
        "turns the test off for fully visible links)", low=0.0, low_open=True)
    a_eps: float = option_field(
        2e-5, "smallest area the solver subdivides, as a fraction of the scene's total area",
        low=0.0, low_open=True, high=1.0)
    partial_eps: float = option_field(
        0.25, "the threshold of partly visible links is bf_eps times this", low=0.0, low_open=True, high=1.0)
    f_eps: float = option_field(
        1.0, "also refine a link whose form factor (either way) exceeds this, so no link's source subtends "
        "a large solid angle (Hanrahan, Salzman and Aupperle's oracle); 1 disables it", low=0.0, low_open=True)
    rays_per_link: int = option_field(16, "shadow rays per link", low=1, high=4096)
    max_rounds: int = option_field(6, "solve -> refine rounds at most", low=1, high=1000)
    residual: float = option_field(
        1e-6, "Jacobi stops when max |B_new - B| / max |B| falls below this", low=0.0, low_open=True,
        high=1.0, high_open=True)
    max_iterations: int = option_field(5000, "Jacobi iterations per solve at most", low=1)
    max_elements: int = option_field(
        400_000, "refinement stops subdividing past this many elements (a safety net)", low=1)
    seed: int = option_field(0, "seed of the shadow rays and of the display render", low=0, high=2**32 - 1)
    variant: str | None = option_field(
        None, "Mitsuba variant (default: $RADIOSITY_VARIANT, else llvm_ad_rgb)", type=str, nullable=True)
    exact_direct: bool = option_field(
        False, "display direct lighting evaluated exactly at the display's points (the visible part of each "
        "emitter by backprojection, radiosity.visibility.backprojection) plus the hierarchical solution's "
        "indirect part")
    contact_refine: bool = option_field(
        True, "before linking, subdivide the leaves that a contact line crosses (where an occluder touches a "
        "surface) down to the smallest area refined")
    source_tau: float = option_field(
        0.3, "in the last gather, a link's source is replaced by its children while its radius exceeds this "
        "times its distance from the receiving leaf (0: never)", low=0.0)
    source_moments: bool = option_field(
        True, "in the last gather, each source's linear variation of radiosity (its first moment over its "
        "leaves) is gathered with the kernel's gradient, besides its mean")
    source_shapes: bool = option_field(
        True, "in the last gather and the display's point values, a leaf source large seen from its receiver whose "
        "direct light varies across it is gathered over its parts with that variation, besides its mean "
        "(radiosity.solver.source_shapes)")
    interp_eps: float = option_field(
        0.0, "refine a leaf while its area (as a fraction of the scene's) times the squared relative error of "
        "the quadratic interpolant of its point values at its centre exceeds this (point collocation, "
        "radiosity.solver.points; 0: off)", low=0.0)
    interp_a_eps: float = option_field(
        1e-6, "smallest area refined for interpolation, as a fraction of the scene's total area",
        low=0.0, low_open=True, high=1.0)
    leaf_gather: bool = option_field(
        True, "in the last solve each leaf gathers every link on itself and its ancestors with its own quadrature "
        "points (sources pushed down by source_tau, partly visible pairs' visibility measured again from the "
        "leaf) instead of inheriting the receiver's mean through the push (False: the classic push)")
    clustering: str = option_field(
        "auto", "volume clustering (radiosity.solver.clusters): 'on' starts from the root cluster's self-link and "
        "links far groups of surfaces as clusters, 'off' links every facing pair of roots at the start, 'auto' "
        "clusters scenes of more than 100 roots", choices=("auto", "on", "off"))

    def __post_init__(self):
        check_fields(self, "solver settings")
