# Which scenes to run and how to sweep them; nothing physical lives here (see workflows/scenes/).
# Override on the command line: snakemake --cores 2 --config scenes=paper
scenes: [demo]
# sweeps: a list of values for any dotted scene key; one run per combination, e.g.
#   sweeps:
#     demo:
#       impact.speed: [10, 20, 40]
sweeps: {}
# MPI ranks per impact run (passed as Snakemake threads; 1 = serial LIGGGHTS)
ranks: 1
