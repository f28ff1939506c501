"""robotctl: the one command-line tool for everything a person does by hand."""
