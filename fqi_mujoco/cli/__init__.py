"""The command line: `main` (the parser and the exit-status rule), `commands` (each
subcommand's run), `reporter` (progress and notes on stderr) and `startup` (what the
process does once, before a command runs)."""
