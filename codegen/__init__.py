"""C code generation, emission only (a law + a config -> files): the typed IR and its passes, the printer
for CasADi expression graphs, the template specs and the Jinja2 templates.  Compiling and running the C
is :mod:`smcgen.cbuild`'s."""
