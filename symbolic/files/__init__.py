"""Layer 14: design files (loading re-proves every claim), the HTML report and the printed verdict."""
