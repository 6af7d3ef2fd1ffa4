"""What a reader looks at: figures of runs and sweeps and the HTML report of a results folder."""
