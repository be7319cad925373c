"""The column itself: its parameters, its equations of motion for general N (from the energies),
the driven column of Sec. 7 and a reference time integration. Imports nothing else of nhfmu."""
