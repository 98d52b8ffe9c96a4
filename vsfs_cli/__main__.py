"""python -m vsfs_cli: the same as the vsfs command."""

from vsfs_cli.cli.app import main

if __name__ == "__main__":
    main()
