"""Force models: terramechanics primitives, lateral resistance, the quasi-steady slope model."""
