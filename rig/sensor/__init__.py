"""The 3D force/moment sensor of Section 6: its equations and its channel scaling, shared by host and sim."""
