"""Readers and writers: OpenLAP vehicle/track workbooks, logged-data CSVs, saved models, templates."""
