"""The optuna study behind identification: the storages a study lives in (journal, SQLite, databases) with their
locks and timeouts, the samplers, the workers sharing a study (tags, heartbeats, dead workers), and what the study
keeps of the refinements. The numerics (``dea_cli.identify.search``) drive a study through these."""
