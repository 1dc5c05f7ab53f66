"""C code generation: a printer for CasADi expression graphs, Jinja2 templates, build helpers."""
