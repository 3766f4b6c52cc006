"""The ``telescale`` command's subcommands, one module each; each has ``main(argv) -> int``.

The scripts in a checkout's ``scripts/`` with the old names (``run_trial.py``, ``run_study.py``,
...) call the same ``main``.
"""

#: subcommand -> (module, one line for ``telescale --help``)
COMMANDS: dict[str, tuple[str, str]] = {
    "trial": ("telescale.commands.trial", "run one peg-transfer trial and print its score"),
    "study": ("telescale.commands.study", "run the paper's study in silico (or resume one)"),
    "render": ("telescale.commands.render", "render a trial's .npz log to video"),
    "tune": ("telescale.commands.tune", "search a scaling policy's parameters"),
    "compare": ("telescale.commands.compare", "compare two sets of trial records, cell by cell"),
    "keyboard": ("telescale.commands.keyboard", "drive a live trial's masters from the keyboard"),
    "spacemouse": ("telescale.commands.spacemouse", "drive a live trial's masters from a 3D mouse"),
    "bench": ("telescale.commands.bench", "time the protocol's trial mix (or an A/B)"),
}
