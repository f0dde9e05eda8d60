"""HTTP plumbing: reading bodies, keys, negotiation, headers and the one table that maps
failures to HTTP answers (errors.py). Routes are in app/routes/."""
