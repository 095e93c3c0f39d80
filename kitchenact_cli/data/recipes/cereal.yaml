name: cereal
ingredients: [cereal, milk]
utensils: [bowl, spoon]
substitutes: [plate]
