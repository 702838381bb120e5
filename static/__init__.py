"""Teaching text (markdown) and images that the web page and the README show."""
