"""`tactcli plot`: one function per paper figure, each reading earlier stages' files."""
