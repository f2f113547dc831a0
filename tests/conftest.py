"""Suite-wide settings: hypothesis without per-example deadlines (the machine is shared and slow
first calls, e.g. scipy imports, are not what the property tests check)."""

from hypothesis import settings

settings.register_profile("grindcell", deadline=None, max_examples=60)
settings.load_profile("grindcell")
