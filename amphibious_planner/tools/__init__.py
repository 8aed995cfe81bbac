"""Command-line programs: offline simulation, paper reproduction."""
