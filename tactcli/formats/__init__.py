"""File formats: one module per format, each declaring its schema once.

docs/formats.md documents every field; readers validate on open and name the
field at fault.
"""
