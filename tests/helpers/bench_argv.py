"""Reading a command line the benchmark builds, for the tests of its stages."""


def option(argv: list[str], name: str) -> str:
    """The value of ``--<name>=<value>`` in ``argv``, which must hold it once."""
    (value,) = [arg.split("=", 1)[1] for arg in argv if arg.startswith(f"--{name}=")]
    return value
