"""``python -m symdyn``: the same as the ``symdyn`` command."""

from symdyn.cli import main

if __name__ == "__main__":
    main(prog_name="symdyn")
