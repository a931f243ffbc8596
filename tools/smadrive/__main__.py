"""`python -m smadrive`: the same command line as the `smadrive` script."""

from smadrive.cli import main

main(prog_name="smadrive")
