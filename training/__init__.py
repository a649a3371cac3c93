"""PhysiInter training pipeline: dataset loading, model, losses, training and export."""
