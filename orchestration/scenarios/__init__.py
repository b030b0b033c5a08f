"""The scenarios of the study (``python -m orchestration <scenario>``) and the report over them."""
