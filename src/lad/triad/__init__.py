"""The triadic interaction: observe -> driver and assistant act -> arbitration -> safety -> simulator step ->
instructor, tick after tick over a lap, recorded in a per-tick trace."""
