"""The scanner adapter: a simulated scanner that sees what the simulated robot holds, or file replay."""
