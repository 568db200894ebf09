"""The part catalog: what a campaign grips, apart from how the simulator models it."""

from gripforce.parts.catalog import SURFACES, Part, PoseRange, builtin_parts, load_part

__all__ = ["SURFACES", "Part", "PoseRange", "builtin_parts", "load_part"]
