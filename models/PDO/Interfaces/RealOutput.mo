within PDO.Interfaces;
connector RealOutput = output Real "Connector with one output signal of type Real"
  annotation (Documentation(info="<html><p>A causal Real output.</p></html>"));
