within PDO.Interfaces;
connector RealInput = input Real "Connector with one input signal of type Real"
  annotation (Documentation(info="<html><p>A causal Real input.</p></html>"));
