"""``python -m sb3_robosoccer.cli``: the ``robosoccer`` command."""

from sb3_robosoccer.cli.app import app

app(prog_name="robosoccer")
