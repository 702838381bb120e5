"""What the page teaches with: the paper's equations with this tick's numbers."""
