"""Ray tracing: scenes (a Hamiltonian, a camera, start rules, objects, a sky), scene
files, and trace(), which integrates rays through a scene's kernel."""
