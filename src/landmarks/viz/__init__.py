"""Drawing only (galleries, overlays): any room may call it, and it imports no other room."""
