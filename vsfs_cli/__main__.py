"""python -m vsfs_cli: the same as the vsfs command."""

from vsfs_cli.cli import main

if __name__ == "__main__":
    main()
