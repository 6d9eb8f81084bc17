"""Parameters, scenarios, launcher, recorder node, metrics, plots and the biped command-line tool."""
