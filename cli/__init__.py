"""The thin command-line shell of briq (installed as ``briq.cli``)."""
