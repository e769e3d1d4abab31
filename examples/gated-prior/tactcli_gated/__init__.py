"""An example tactcli plug-in package: a confidence-gated weighted prior."""

__version__ = "0.1.0"
