"""``python -m ertchd.cli``: the ``ertchd`` command."""

from ertchd.cli import app

app()
