"""labrig.tui: the terminal UI (Textual), the only package of labrig that imports textual.

``labrig tui`` (commands.py) starts :class:`labrig.tui.app.LabrigApp`; the
screens ask the core (labrig.acquire, .calibrate, .track, .trial) to do the
work in thread workers and show progress, results and errors.
"""
