"""The exception hierarchy of foldtree.

Every error foldtree raises on purpose derives from :class:`FoldtreeError`, so a caller (the CLI,
a behaviour, the bridge) can catch "our" failures in one place and let programming errors
propagate. Messages say what was wrong, where, and what to do about it.
"""


class FoldtreeError(Exception):
    """Root of all foldtree errors."""


class InputError(FoldtreeError):
    """Bad input from a file, socket or command line (CLI exit code 2)."""


class SegmentationError(FoldtreeError):
    """No garment could be separated from the background of an image."""


class SkeletonError(FoldtreeError):
    """The skeleton graph could not be built or indexed."""


class SchemaError(InputError):
    """A serialized document (skeleton, plan, decision file) does not follow its schema."""
