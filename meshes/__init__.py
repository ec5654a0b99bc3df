"""The BR-400 cab generator (parametric geometry, structured mesher) and its committed files."""
