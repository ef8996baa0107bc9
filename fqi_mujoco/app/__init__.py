"""The application: start-up, the command line, its subcommands and the benchmark."""
