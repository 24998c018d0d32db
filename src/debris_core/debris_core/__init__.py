"""Shared GNC core: dynamics (one definition for NMPC and simulator), worlds, contract."""
