"""fivebar-fmi orchestration: run the five-bar FMUs and the study's scenarios."""

__version__ = "0.1.0"
